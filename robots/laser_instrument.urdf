<?xml version="1.0"?>
<!--
  Krupa's laser-pointing instrument (seed 003, "Experimental setup"): a 4 mm instrument through a
  10 mm trocar on the 4-DOF fulcrum holder (the same virtual RCM chain as laparoscope_holder.urdf:
  trocar_pitch about x, trocar_yaw about y, insertion along the shaft z, roll about the shaft).

  At the tip (link "tip", z along the shaft, pointing into the abdomen):
    fibre_0 .. fibre_3  four laser fibres on a 3.5 mm ring around the shaft, at 90 degrees, each beam (its frame's
                        z axis) diverging 3 degrees outward: four spots around the axis' hit point
    led_0 .. led_2      three LED markers on the shaft axis, 10, 30 and 50 mm behind the tip
  The shaft (visual only: ray casts pass it) extends 0.3 m back from the tip. Units: metres, radians.
  Every link's inertial origin is its link frame (world/scene.py reads link poses through it).
-->
<robot name="laser_instrument">
  <link name="trocar">
    <inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual>
      <geometry><cylinder radius="0.005" length="0.02"/></geometry>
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

  <link name="shaft">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual>
      <origin xyz="0 0 -0.15" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002" length="0.3"/></geometry>
      <material name="steel"><color rgba="0.45 0.45 0.5 1"/></material>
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

  <link name="fibre_0"><inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fibre_0_mount" type="fixed">
    <parent link="tip"/><child link="fibre_0"/>
    <origin xyz="0.0035 0 0" rpy="0 0.05235987755982988 0"/>
  </joint>
  <link name="fibre_1"><inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fibre_1_mount" type="fixed">
    <parent link="tip"/><child link="fibre_1"/>
    <origin xyz="0 0.0035 0" rpy="-0.05235987755982988 0 0"/>
  </joint>
  <link name="fibre_2"><inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fibre_2_mount" type="fixed">
    <parent link="tip"/><child link="fibre_2"/>
    <origin xyz="-0.0035 0 0" rpy="0 -0.05235987755982988 0"/>
  </joint>
  <link name="fibre_3"><inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="fibre_3_mount" type="fixed">
    <parent link="tip"/><child link="fibre_3"/>
    <origin xyz="0 -0.0035 0" rpy="0.05235987755982988 0 0"/>
  </joint>

  <link name="led_0"><inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="led_0_mount" type="fixed">
    <parent link="tip"/><child link="led_0"/>
    <origin xyz="0 0 -0.010" rpy="0 0 0"/>
  </joint>
  <link name="led_1"><inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="led_1_mount" type="fixed">
    <parent link="tip"/><child link="led_1"/>
    <origin xyz="0 0 -0.030" rpy="0 0 0"/>
  </joint>
  <link name="led_2"><inertial><mass value="0.001"/><inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="led_2_mount" type="fixed">
    <parent link="tip"/><child link="led_2"/>
    <origin xyz="0 0 -0.050" rpy="0 0 0"/>
  </joint>
</robot>
