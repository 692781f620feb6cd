<?xml version="1.0"?>
<!-- A two-link arm as URDF (continuous joints: URDF revolute joints carry limits, which the harness refuses) for tests/test_engines.py and tests/test_pinocchio.py -->
<robot name="two_link">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0 0 -0.4" rpy="0 0 0"/><mass value="1.2"/>
      <inertia ixx="0.07" ixy="0.001" ixz="0" iyy="0.06" iyz="0.002" izz="0.02"/></inertial>
  </link>
  <link name="lower">
    <inertial><origin xyz="0.05 0 -0.3" rpy="0.1 0 0"/><mass value="0.6"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.005"/></inertial>
  </link>
  <joint name="shoulder" type="continuous"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="1 0 0"/><dynamics damping="0.05"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 -0.8" rpy="0 0.2 0"/><axis xyz="0 1 1"/></joint>
</robot>
