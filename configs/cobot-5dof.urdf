<?xml version="1.0"?>
<!-- Paper C's 5-DOF MR cobot (joint 2 is the one the paper tests). The paper gives no link lengths,
     masses or inertias: every number here is *chosen*, except that joint 2's inertia about its axis in
     the upright test pose is M[1,1](q = 0) = 1.824 kg m^2 (paper C: 10 mJ at 6 deg/s, eq. 15).
     Link 2 is two physical bodies: its structural tube (1.5 kg, an 80 mm thin-walled tube 0.4 m long,
     I = m (r^2/2 + L^2/12) across, m r^2 along) and the clutch pack it carries (`link2_clutch_pack`,
     fixed to link 2: the clutch pairs and belt shafts of joints 3-5, 3.0 kg, a solid cylinder of radius
     0.06 m and length 0.15 m whose axis is parallel to joint 2's, I = m r^2/2 about it and
     m (3 r^2 + L^2)/12 across). The pack's distance from joint 2, 0.33843 m, is the one unknown solved so
     that M[1,1](q = 0) = 1.824 kg m^2 with every body's principal inertias positive and obeying the
     triangle inequality (`mract.arm.model.validate_urdf_inertias`, checked at load).
     Axes: j1 base yaw (z), j2 shoulder, j3 elbow, j4 wrist pitch (y), j5 wrist roll (z). -->
<robot name="cobot-5dof">
  <link name="base_link"/>
  <link name="link1">
    <inertial><origin xyz="0 0 0.10"/><mass value="3.0"/>
      <inertia ixx="0.015" iyy="0.015" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 0.20"/><mass value="1.5"/>
      <inertia ixx="0.0212" iyy="0.0212" izz="0.0024" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link2_clutch_pack">
    <inertial><origin xyz="0 0 0"/><mass value="3.0"/>
      <inertia ixx="0.008325" iyy="0.0054" izz="0.008325" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link3">
    <inertial><origin xyz="0 0 0.175"/><mass value="2.0"/>
      <inertia ixx="0.0205" iyy="0.0205" izz="0.003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link4">
    <inertial><origin xyz="0 0 0.05"/><mass value="0.6"/>
      <inertia ixx="0.0008" iyy="0.0008" izz="0.0005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="link5">
    <inertial><origin xyz="0 0 0.04"/><mass value="0.4"/>
      <inertia ixx="0.0004" iyy="0.0004" izz="0.0003" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.20"/><axis xyz="0 0 1"/><limit lower="-3.14" upper="3.14" effort="200" velocity="3"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.20"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="200" velocity="3"/></joint>
  <joint name="link2_clutch_pack_fixed" type="fixed"><parent link="link2"/><child link="link2_clutch_pack"/>
    <origin xyz="0 0 0.338432662"/></joint>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/>
    <origin xyz="0 0 0.40"/><axis xyz="0 1 0"/><limit lower="-2.4" upper="2.4" effort="200" velocity="3"/></joint>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="link4"/>
    <origin xyz="0 0 0.35"/><axis xyz="0 1 0"/><limit lower="-2.0" upper="2.0" effort="100" velocity="3"/></joint>
  <joint name="j5" type="revolute"><parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.10"/><axis xyz="0 0 1"/><limit lower="-3.14" upper="3.14" effort="100" velocity="3"/></joint>
  <joint name="tool_fixed" type="fixed"><parent link="link5"/><child link="tool"/>
    <origin xyz="0 0 0.08"/></joint>
</robot>
