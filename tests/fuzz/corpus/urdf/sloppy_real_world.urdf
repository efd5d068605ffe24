<robot name="sloppy">
  <material name="grey"><texture/></material>
  <link name="base"><visual><geometry><mesh filename="package://nowhere/base.stl" scale="0.001 0.001 0.001"/></geometry></visual></link>
  <link name="finger"><collision><geometry><cylinder radius="0.01" length="0.05"/></geometry></collision></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="finger"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/></joint>
  <gazebo reference="finger"><mu1>1.0</mu1></gazebo>
</robot>
