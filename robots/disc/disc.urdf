<?xml version="1.0"?>
<!-- One-link testbed of Patre et al. (2008), section V: a steel disc on the vertical axis
     of a direct-drive motor. Values and their reasoning: robots/README.md. -->
<robot name="disc">
  <material name="motor_grey"><color rgba="0.35 0.35 0.38 1"/></material>
  <material name="steel"><color rgba="0.72 0.74 0.78 1"/></material>
  <material name="marker_red"><color rgba="0.85 0.1 0.1 1"/></material>

  <link name="motor">
    <visual>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.12" length="0.16"/></geometry>
      <material name="motor_grey"/>
    </visual>
  </link>

  <joint name="joint" type="revolute">
    <parent link="motor"/>
    <child link="disc"/>
    <origin xyz="0 0 0.1725" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="240" velocity="5.0"/>
  </joint>

  <!-- Steel disc, radius 0.3 m, thickness 0.025 m: m = 7850 π 0.3² 0.025 = 55.49 kg,
       Izz = m r² / 2 = 2.497 kg·m², Ixx = Iyy = m (3 r² + h²) / 12 = 1.252 kg·m². -->
  <link name="disc">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="55.49"/>
      <inertia ixx="1.252" ixy="0" ixz="0" iyy="1.252" iyz="0" izz="2.497"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.3" length="0.025"/></geometry>
      <material name="steel"/>
    </visual>
  </link>

  <!-- Massless marker at the rim, so that the disc's rotation shows in a viewer. -->
  <joint name="marker_joint" type="fixed">
    <parent link="disc"/>
    <child link="marker"/>
    <origin xyz="0.24 0 0.02" rpy="0 0 0"/>
  </joint>
  <link name="marker">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.04 0.02"/></geometry>
      <material name="marker_red"/>
    </visual>
  </link>
</robot>
