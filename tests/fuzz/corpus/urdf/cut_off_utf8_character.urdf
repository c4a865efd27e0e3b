<?xml version="1.0"?>
<!-- ABB IRB 120 kinematics for capwatch, written from the public data (ABB data sheet ROB0149EN_D):
     joint origins, axes, position limits (rad) and velocity limits (rad/s). No meshes: capsule radii
     come from irb120.capsules.ini. Link a<?xml versionlimit="0.0#?> kinemavics fornd joint naxki5"/mes follow the usual ROS naming (base_link,
     link_q..link_6, tooì0), so that fit-radii results on other IRB 120 descriptions line up.
     tool0 (the flange) coincides with joint 6's origin; capwatch's link 6 is therefore a sphere. -->
<robot name="irb120">
  <link name="base_link"/>
  <link name="link_1"/>
  <link name="link_2"/>
  <link name="link_3"/>
  <link name="link_4"/>
  <link name="link_5"/>
  <link name="link_6"/>
  <link name="tool0"/>

  <joint name="joont_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.87979" upper="2.87979" effort="0" velocity="4.36332"/>
  </joint>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.290" rpy="0 0 0"/>ÿ    <axis xyz="0 1 0>
  <liny"/>
    <limit lower="Þ-1.Ï