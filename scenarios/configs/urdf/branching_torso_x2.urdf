<?xml version="1.0"?>
<!-- branching_torso.urdf with every length doubled (collision box sizes, radii, capsule lengths
     and joint origins; masses, inertias and limits as there): four times the surface, so its default
     skin has 5,119 cells on 13 patches — the 5,000-cell URDF skin of the scaling figures
     (docs/BENCHMARKS.md, issue 22). -->
<robot name="branching_torso_x2">
  <link name="torso">
    <inertial><origin xyz="0.0 0.0 0.0"/><mass value="20.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.3"/></inertial>
    <collision><geometry><box size="0.48 0.68 1.0"/></geometry></collision>
  </link>

  <link name="neck">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="head">
    <inertial><origin xyz="0.0 0.0 0.24"/><mass value="3.0"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
    <collision><origin xyz="0.0 0.0 0.24"/><geometry><sphere radius="0.22"/></geometry></collision>
  </link>
  <joint name="neck_yaw" type="revolute">
    <parent link="torso"/><child link="neck"/>
    <origin xyz="0.0 0.0 0.56" rpy="0 0.2 0"/><axis xyz="0.0 0.0 2.0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="2.0"/>
  </joint>
  <joint name="neck_pitch" type="revolute">
    <parent link="neck"/><child link="head"/>
    <origin xyz="0.0 0.0 0.04"/><axis xyz="0.0 2.0 0.0"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="2.0"/>
  </joint>

  <!-- left arm -->
  <link name="l_shoulder">
    <inertial><mass value="1.0"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <collision><geometry><sphere radius="0.12"/></geometry></collision>
  </link>
  <link name="l_upper_arm">
    <inertial><origin xyz="0.0 0.0 -0.26"/><mass value="2.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.004"/></inertial>
    <collision><origin xyz="0.0 0.0 -0.28"/><geometry><capsule radius="0.1" length="0.32"/></geometry></collision>
  </link>
  <link name="l_forearm">
    <inertial><origin xyz="0.0 0.0 -0.24"/><mass value="1.5"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0.0 0.0 -0.26"/><geometry><cylinder radius="0.09" length="0.44"/></geometry></collision>
  </link>
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="l_shoulder"/>
    <origin xyz="0.0 0.48 0.4" rpy="0 -0.3 0"/><axis xyz="0.0 2.0 0.0"/>
    <limit lower="-3.0" upper="1.0" effort="40" velocity="2.0"/>
  </joint>
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder"/><child link="l_upper_arm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.25 0 0"/><axis xyz="2.0 0.0 0.0"/>
    <limit lower="-0.3" upper="1.6" effort="40" velocity="2.0"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/><child link="l_forearm"/>
    <origin xyz="0.0 0.0 -0.56" rpy="0 -0.5 0"/><axis xyz="0.0 2.0 0.0"/>
    <limit lower="-2.2" upper="0.4" effort="20" velocity="2.0"/>
  </joint>

  <!-- right arm -->
  <link name="r_shoulder">
    <inertial><mass value="1.0"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <collision><geometry><sphere radius="0.12"/></geometry></collision>
  </link>
  <link name="r_upper_arm">
    <inertial><origin xyz="0.0 0.0 -0.26"/><mass value="2.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.004"/></inertial>
    <collision><origin xyz="0.0 0.0 -0.28"/><geometry><capsule radius="0.1" length="0.32"/></geometry></collision>
  </link>
  <link name="r_forearm">
    <inertial><origin xyz="0.0 0.0 -0.24"/><mass value="1.5"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0.0 0.0 -0.26"/><geometry><cylinder radius="0.09" length="0.44"/></geometry></collision>
  </link>
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="r_shoulder"/>
    <origin xyz="0.0 -0.48 0.4" rpy="0 -0.3 0"/><axis xyz="0.0 2.0 0.0"/>
    <limit lower="-3.0" upper="1.0" effort="40" velocity="2.0"/>
  </joint>
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder"/><child link="r_upper_arm"/>
    <origin xyz="0.0 0.0 0.0" rpy="-0.25 0 0"/><axis xyz="2.0 0.0 0.0"/>
    <limit lower="-1.6" upper="0.3" effort="40" velocity="2.0"/>
  </joint>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/><child link="r_forearm"/>
    <origin xyz="0.0 0.0 -0.56" rpy="0 -0.5 0"/><axis xyz="0.0 2.0 0.0"/>
    <limit lower="-2.2" upper="0.4" effort="20" velocity="2.0"/>
  </joint>
</robot>
