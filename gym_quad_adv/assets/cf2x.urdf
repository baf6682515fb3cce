<?xml version="1.0"?>
<!--
  Crazyflie 2.0 in the X configuration, written for gym_quad_adv (not copied from another project).
  One rigid link; its origin is the centre of mass. Mass and principal inertia are the values of
  gym_quad_adv.crazyflie.CF2X (SI units). The paper's table prints 1.4e-3 / 2.17e-3 kg m^2: a units
  slip for the 1.4e-5 / 2.17e-5 used here. The backend loads this file with URDF_USE_INERTIA_FROM_FILE
  and checks the loaded values against CF2X, so the two cannot drift apart silently.
  The collision cylinder (radius 0.06 m, height 0.025 m) only matters if something is added to the world.
-->
<robot name="cf2x">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.027"/>
      <inertia ixx="1.4e-5" ixy="0.0" ixz="0.0" iyy="1.4e-5" iyz="0.0" izz="2.17e-5"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.06" length="0.025"/>
      </geometry>
    </collision>
  </link>
</robot>
