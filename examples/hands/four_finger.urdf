<?xml version="1.0"?>
<!-- A 4-finger robot hand for the custom_hand example of prefgrasp. Written for prefgrasp; Apache-2.0.
     Like the built-in 3-finger hand (same palm frame conventions: z = palm normal, x from the
     thumb toward the opposing fingers), with three opposing fingers, longer links and a wider palm. -->
<robot name="example_4f">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><box size="0.13 0.12 0.03"/></geometry>
    </collision>
  </link>
  <link name="thumb_proximal">
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.011" length="0.06"/></geometry>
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
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="thumb_proximal_joint" type="revolute">
    <parent link="base_link"/>
    <child link="thumb_proximal"/>
    <origin xyz="-0.045 0 0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.5" effort="10" velocity="2"/>
  </joint>
  <joint name="thumb_medial_joint" type="revolute">
    <parent link="thumb_proximal"/>
    <child link="thumb_medial"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.7" effort="10" velocity="2"/>
  </joint>
  <joint name="thumb_distal_joint" type="revolute">
    <parent link="thumb_medial"/>
    <child link="thumb_distal"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1" effort="10" velocity="2"/>
    <mimic joint="thumb_medial_joint" multiplier="0.6" offset="0"/>
  </joint>
  <link name="finger_1_knuckle"/>
  <joint name="finger_1_spread" type="revolute">
    <parent link="base_link"/>
    <child link="finger_1_knuckle"/>
    <origin xyz="0.045 0.04 0.03" rpy="0 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3" upper="0.3" effort="10" velocity="2"/>
  </joint>
  <link name="finger_1_proximal">
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.011" length="0.06"/></geometry>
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
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="finger_1_proximal_joint" type="revolute">
    <parent link="finger_1_knuckle"/>
    <child link="finger_1_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.5" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_1_medial_joint" type="revolute">
    <parent link="finger_1_proximal"/>
    <child link="finger_1_medial"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.7" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_1_distal_joint" type="revolute">
    <parent link="finger_1_medial"/>
    <child link="finger_1_distal"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1" effort="10" velocity="2"/>
    <mimic joint="finger_1_medial_joint" multiplier="0.6" offset="0"/>
  </joint>
  <link name="finger_2_knuckle"/>
  <joint name="finger_2_spread" type="revolute">
    <parent link="base_link"/>
    <child link="finger_2_knuckle"/>
    <origin xyz="0.045 0 0.03" rpy="0 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3" upper="0.3" effort="10" velocity="2"/>
  </joint>
  <link name="finger_2_proximal">
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.011" length="0.06"/></geometry>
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
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="finger_2_proximal_joint" type="revolute">
    <parent link="finger_2_knuckle"/>
    <child link="finger_2_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.5" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_2_medial_joint" type="revolute">
    <parent link="finger_2_proximal"/>
    <child link="finger_2_medial"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.7" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_2_distal_joint" type="revolute">
    <parent link="finger_2_medial"/>
    <child link="finger_2_distal"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1" effort="10" velocity="2"/>
    <mimic joint="finger_2_medial_joint" multiplier="0.6" offset="0"/>
  </joint>
  <link name="finger_3_knuckle"/>
  <joint name="finger_3_spread" type="revolute">
    <parent link="base_link"/>
    <child link="finger_3_knuckle"/>
    <origin xyz="0.045 -0.04 0.03" rpy="0 0 3.1415926535897931"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.3" upper="0.3" effort="10" velocity="2"/>
  </joint>
  <link name="finger_3_proximal">
    <collision>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.011" length="0.06"/></geometry>
    </collision>
  </link>
  <link name="finger_3_medial">
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.01" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="finger_3_distal">
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.009" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="finger_3_proximal_joint" type="revolute">
    <parent link="finger_3_knuckle"/>
    <child link="finger_3_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="1.5" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_3_medial_joint" type="revolute">
    <parent link="finger_3_proximal"/>
    <child link="finger_3_medial"/>
    <origin xyz="0 0 0.06" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.7" effort="10" velocity="2"/>
  </joint>
  <joint name="finger_3_distal_joint" type="revolute">
    <parent link="finger_3_medial"/>
    <child link="finger_3_distal"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1" effort="10" velocity="2"/>
    <mimic joint="finger_3_medial_joint" multiplier="0.6" offset="0"/>
  </joint>
</robot>
