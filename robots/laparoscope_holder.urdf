<?xml version="1.0"?>
<!--
  Fulcrum-constrained 4-DOF laparoscope holder, as a virtual remote-centre-of-motion chain
  (Krupa 2003; seed 003 "Kinematics in laparoscopic surgery").

  Frame "trocar" (the root) sits at the incision point, its z axis the nominal shaft direction
  into the abdomen. Every joint axis passes through the trocar point:
    trocar_pitch  revolute about trocar x
    trocar_yaw    revolute about the pitched y
    insertion     prismatic along the shaft (z): distance from the trocar point to the scope tip
    roll          revolute about the shaft
  so the shaft always goes through the trocar point by construction.

  Camera frames (OpenCV convention: z along the optical axis, x right, y down), fixed at the tip:
    camera_0deg   forward-viewing scope
    camera_30deg  30 degree oblique scope: optical axis tilted by 30 degrees about the tip x axis
  Units: metres, radians. Loaded by Pinocchio (kinematics) and PyBullet (rendering).
-->
<robot name="laparoscope_holder">
  <link name="trocar">
    <inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual>
      <geometry><cylinder radius="0.008" length="0.02"/></geometry>
      <material name="trocar_grey"><color rgba="0.35 0.35 0.4 1"/></material>
    </visual>
  </link>

  <link name="pitch_link">
    <inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="trocar_pitch" type="revolute">
    <parent link="trocar"/><child link="pitch_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0472" upper="1.0472" effort="10" velocity="1.0"/>
  </joint>

  <link name="yaw_link">
    <inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="trocar_yaw" type="revolute">
    <parent link="pitch_link"/><child link="yaw_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.0472" upper="1.0472" effort="10" velocity="1.0"/>
  </joint>

  <!-- The shaft: the insertion joint places this link's origin at the scope tip. -->
  <link name="shaft">
    <inertial><mass value="0.2"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.005" length="0.3"/></geometry>
      <material name="steel"><color rgba="0.7 0.7 0.75 1"/></material>
    </visual>
  </link>
  <joint name="insertion" type="prismatic">
    <parent link="yaw_link"/><child link="shaft"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.02" upper="0.25" effort="50" velocity="0.05"/>
  </joint>

  <link name="tip">
    <inertial><mass value="0.01"/><inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="roll" type="revolute">
    <parent link="shaft"/><child link="tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1416" upper="3.1416" effort="10" velocity="1.5"/>
  </joint>

  <link name="camera_0deg">
    <inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="camera_0deg_mount" type="fixed">
    <parent link="tip"/><child link="camera_0deg"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="camera_30deg">
    <inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="camera_30deg_mount" type="fixed">
    <parent link="tip"/><child link="camera_30deg"/>
    <origin xyz="0 0 0" rpy="0.5235987755982988 0 0"/>
  </joint>
</robot>
