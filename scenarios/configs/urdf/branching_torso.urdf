<?xml version="1.0"?>
<!-- A branching test robot for kinematic self-exploration (001 §4): a static torso (the root)
     with three limbs — a 2-DoF head and two 3-DoF arms (shoulder pitch, shoulder roll, elbow).
     No skin section: the body crate tiles a default skin over the collision geometry, at least
     one cell per link. No joint axis is vertical at q = 0 (the arms hang tilted forward). -->
<robot name="branching_torso">
  <link name="torso">
    <inertial><origin xyz="0 0 0"/><mass value="20.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.3"/></inertial>
    <collision><geometry><box size="0.24 0.34 0.5"/></geometry></collision>
  </link>

  <link name="neck">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="head">
    <inertial><origin xyz="0 0 0.12"/><mass value="3.0"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.015"/></inertial>
    <collision><origin xyz="0 0 0.12"/><geometry><sphere radius="0.11"/></geometry></collision>
  </link>
  <joint name="neck_yaw" type="revolute">
    <parent link="torso"/><child link="neck"/>
    <origin xyz="0 0 0.28" rpy="0 0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="2.0"/>
  </joint>
  <joint name="neck_pitch" type="revolute">
    <parent link="neck"/><child link="head"/>
    <origin xyz="0 0 0.02"/><axis xyz="0 1 0"/>
    <limit lower="-0.6" upper="0.6" effort="10" velocity="2.0"/>
  </joint>

  <!-- left arm -->
  <link name="l_shoulder">
    <inertial><mass value="1.0"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <collision><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="l_upper_arm">
    <inertial><origin xyz="0 0 -0.13"/><mass value="2.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.004"/></inertial>
    <collision><origin xyz="0 0 -0.14"/><geometry><capsule radius="0.05" length="0.16"/></geometry></collision>
  </link>
  <link name="l_forearm">
    <inertial><origin xyz="0 0 -0.12"/><mass value="1.5"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 -0.13"/><geometry><cylinder radius="0.045" length="0.22"/></geometry></collision>
  </link>
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="l_shoulder"/>
    <origin xyz="0 0.24 0.2" rpy="0 -0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="1.0" effort="40" velocity="2.0"/>
  </joint>
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder"/><child link="l_upper_arm"/>
    <origin xyz="0 0 0" rpy="0.25 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="1.6" effort="40" velocity="2.0"/>
  </joint>
  <joint name="l_elbow" type="revolute">
    <parent link="l_upper_arm"/><child link="l_forearm"/>
    <origin xyz="0 0 -0.28" rpy="0 -0.5 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="0.4" effort="20" velocity="2.0"/>
  </joint>

  <!-- right arm -->
  <link name="r_shoulder">
    <inertial><mass value="1.0"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
    <collision><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="r_upper_arm">
    <inertial><origin xyz="0 0 -0.13"/><mass value="2.5"/>
      <inertia ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="0.004"/></inertial>
    <collision><origin xyz="0 0 -0.14"/><geometry><capsule radius="0.05" length="0.16"/></geometry></collision>
  </link>
  <link name="r_forearm">
    <inertial><origin xyz="0 0 -0.12"/><mass value="1.5"/>
      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.002"/></inertial>
    <collision><origin xyz="0 0 -0.13"/><geometry><cylinder radius="0.045" length="0.22"/></geometry></collision>
  </link>
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="torso"/><child link="r_shoulder"/>
    <origin xyz="0 -0.24 0.2" rpy="0 -0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.0" upper="1.0" effort="40" velocity="2.0"/>
  </joint>
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder"/><child link="r_upper_arm"/>
    <origin xyz="0 0 0" rpy="-0.25 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1.6" upper="0.3" effort="40" velocity="2.0"/>
  </joint>
  <joint name="r_elbow" type="revolute">
    <parent link="r_upper_arm"/><child link="r_forearm"/>
    <origin xyz="0 0 -0.28" rpy="0 -0.5 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.2" upper="0.4" effort="20" velocity="2.0"/>
  </joint>
</robot>
