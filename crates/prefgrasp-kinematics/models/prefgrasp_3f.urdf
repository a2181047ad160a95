<?xml version="1.0"?>
<!-- prefgrasp built-in 3-finger robot hand. Written for prefgrasp; Apache-2.0.
     The 3-finger and 2-finger hands share every parameter (palm, finger links, joint
     axes and limits, couplings) except the number of fingers: the fingers opposing the
     thumb are spread evenly across the palm (y = +-0.03 for two, y = 0 for one).
     Frames: root `base_link` is the palm (wrist mount at its origin); z is the palm normal,
     x points from the thumb toward the opposing fingers. Each finger rises along +z and
     curls toward the palm centre; its distal joint follows the medial one (<mimic>, 1/2). -->
<robot name="prefgrasp_3f">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.12 0.09 0.03"/></geometry>
    </collision>
  </link>
  <link name="thumb_proximal">
    <collision>
      <origin xyz="0 0 0.0275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.011" length="0.055"/></geometry>
    </collision>
  </link>
  <link name="thumb_medial">
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="thumb_distal">
    <collision>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.035"/></geometry>
    </collision>
  </link>
  <joint name="thumb_proximal_joint" type="revolute">
    <parent link="base_link"/>
    <child link="thumb_proximal"/>
    <origin xyz="-0.04 0 0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <joint name="thumb_medial_joint" type="revolute">
    <parent link="thumb_proximal"/>
    <child link="thumb_medial"/>
    <origin xyz="0 0 0.055" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="10" velocity="2"/>
  </joint>
  <joint name="thumb_distal_joint" type="revolute">
    <parent link="thumb_medial"/>
    <child link="thumb_distal"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.8" effort="10" velocity="2"/>
    <mimic joint="thumb_medial_joint" multiplier="0.5" offset="0"/>
  </joint>
  <link name="finger_1_knuckle"/>
  <joint name="finger_1_spread" type="revolute">
    <parent link="base_link"/>
    <child link="finger_1_knuckle"/>
    <origin xyz="0.04 0.03 0.03" rpy="0 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="10" velocity="2"/>
  </joint>
  <link name="finger_1_proximal">
    <collision>
      <origin xyz="0 0 0.0275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.011" length="0.055"/></geometry>
    </collision>
  </link>
  <link name="finger_1_medial">
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="finger_1_distal">
    <collision>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.035"/></geometry>
    </collision>
  </link>
  <joint name="finger_1_proximal_joint" type="revolute">
    <parent link="finger_1_knuckle"/>
    <child link="finger_1_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_1_medial_joint" type="revolute">
    <parent link="finger_1_proximal"/>
    <child link="finger_1_medial"/>
    <origin xyz="0 0 0.055" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_1_distal_joint" type="revolute">
    <parent link="finger_1_medial"/>
    <child link="finger_1_distal"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.8" effort="10" velocity="2"/>
    <mimic joint="finger_1_medial_joint" multiplier="0.5" offset="0"/>
  </joint>
  <link name="finger_2_knuckle"/>
  <joint name="finger_2_spread" type="revolute">
    <parent link="base_link"/>
    <child link="finger_2_knuckle"/>
    <origin xyz="0.04 -0.03 0.03" rpy="0 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="10" velocity="2"/>
  </joint>
  <link name="finger_2_proximal">
    <collision>
      <origin xyz="0 0 0.0275" rpy="0 0 0"/>
      <geometry><cylinder radius="0.011" length="0.055"/></geometry>
    </collision>
  </link>
  <link name="finger_2_medial">
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="finger_2_distal">
    <collision>
      <origin xyz="0 0 0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.035"/></geometry>
    </collision>
  </link>
  <joint name="finger_2_proximal_joint" type="revolute">
    <parent link="finger_2_knuckle"/>
    <child link="finger_2_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.4" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_2_medial_joint" type="revolute">
    <parent link="finger_2_proximal"/>
    <child link="finger_2_medial"/>
    <origin xyz="0 0 0.055" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_2_distal_joint" type="revolute">
    <parent link="finger_2_medial"/>
    <child link="finger_2_distal"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.8" effort="10" velocity="2"/>
    <mimic joint="finger_2_medial_joint" multiplier="0.5" offset="0"/>
  </joint>
</robot>
