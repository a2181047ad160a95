<?xml version="1.0"?>
<!-- prefgrasp built-in human right hand (thumb, index, middle). Written for prefgrasp; Apache-2.0.
     Frames: root `wrist`; x from wrist toward the fingertips, z out of the palm (palm normal),
     y = z cross x, so the thumb of this right hand lies on the -y side. Lengths in metres,
     typical adult proportions; angles in radians. DIP joints follow PIP (<mimic>, 2/3). -->
<robot name="prefgrasp_human_right">
  <link name="wrist"/>
  <link name="palm">
    <collision>
      <origin xyz="0.045 0 0" rpy="0 0 0"/>
      <geometry><box size="0.09 0.08 0.025"/></geometry>
    </collision>
  </link>
  <joint name="wrist_to_palm" type="fixed">
    <parent link="wrist"/>
    <child link="palm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="index_base"/>
  <link name="index_proximal">
    <collision>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.009" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="index_middle">
    <collision>
      <origin xyz="0.0125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
    </collision>
  </link>
  <link name="index_distal">
    <collision>
      <origin xyz="0.01 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0081" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="index_mcp_abd" type="revolute">
    <parent link="palm"/>
    <child link="index_base"/>
    <origin xyz="0.09 0.022 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="10" velocity="2"/>
  </joint>
  <joint name="index_mcp" type="revolute">
    <parent link="index_base"/>
    <child link="index_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.2" upper="1.6" effort="10" velocity="2"/>
  </joint>
  <joint name="index_pip" type="revolute">
    <parent link="index_proximal"/>
    <child link="index_middle"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.75" effort="10" velocity="2"/>
  </joint>
  <joint name="index_dip" type="revolute">
    <parent link="index_middle"/>
    <child link="index_distal"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.2" effort="10" velocity="2"/>
    <mimic joint="index_pip" multiplier="0.666667" offset="0"/>
  </joint>
  <link name="middle_base"/>
  <link name="middle_proximal">
    <collision>
      <origin xyz="0.025 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.009" length="0.05"/></geometry>
    </collision>
  </link>
  <link name="middle_middle">
    <collision>
      <origin xyz="0.015 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.009" length="0.03"/></geometry>
    </collision>
  </link>
  <link name="middle_distal">
    <collision>
      <origin xyz="0.011 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.0081" length="0.022"/></geometry>
    </collision>
  </link>
  <joint name="middle_mcp_abd" type="revolute">
    <parent link="palm"/>
    <child link="middle_base"/>
    <origin xyz="0.092 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.35" upper="0.35" effort="10" velocity="2"/>
  </joint>
  <joint name="middle_mcp" type="revolute">
    <parent link="middle_base"/>
    <child link="middle_proximal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.2" upper="1.6" effort="10" velocity="2"/>
  </joint>
  <joint name="middle_pip" type="revolute">
    <parent link="middle_proximal"/>
    <child link="middle_middle"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.75" effort="10" velocity="2"/>
  </joint>
  <joint name="middle_dip" type="revolute">
    <parent link="middle_middle"/>
    <child link="middle_distal"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1.2" effort="10" velocity="2"/>
    <mimic joint="middle_pip" multiplier="0.666667" offset="0"/>
  </joint>
  <link name="thumb_base"/>
  <link name="thumb_metacarpal">
    <collision>
      <origin xyz="0.0225 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.011" length="0.045"/></geometry>
    </collision>
  </link>
  <link name="thumb_proximal">
    <collision>
      <origin xyz="0.016 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.01" length="0.032"/></geometry>
    </collision>
  </link>
  <link name="thumb_distal">
    <collision>
      <origin xyz="0.0125 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.009" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="thumb_cmc_opp" type="revolute">
    <parent link="palm"/>
    <child link="thumb_base"/>
    <origin xyz="0.025 -0.028 0" rpy="0 0 -0.8"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="0.3" effort="10" velocity="2"/>
  </joint>
  <joint name="thumb_cmc_flex" type="revolute">
    <parent link="thumb_base"/>
    <child link="thumb_metacarpal"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.2" upper="1" effort="10" velocity="2"/>
  </joint>
  <joint name="thumb_mcp" type="revolute">
    <parent link="thumb_metacarpal"/>
    <child link="thumb_proximal"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="1" effort="10" velocity="2"/>
  </joint>
  <joint name="thumb_ip" type="revolute">
    <parent link="thumb_proximal"/>
    <child link="thumb_distal"/>
    <origin xyz="0.032 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.2" upper="1.4" effort="10" velocity="2"/>
  </joint>
</robot>
