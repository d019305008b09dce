<!-- Simplified hovercraft, thesis eq. (4.11) reduced from (4.10):
     x = (x1, x2, x3, x4) = (position x, position y, heading, yaw rate).
     Surge and sway velocity servos at the centre of mass hold both body-frame
     velocities at v (the thesis's preliminary feedbacks u1, u2); the input u is the
     yaw torque on the yaw inertia m33, with yaw damping d33. models.physics writes
     the mass m11 (= m22), m33, d33, gains and limits from the parameters. -->
<mujoco model="hovercraft">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.60 0.75 0.88" rgb2="0.52 0.68 0.82" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="2 2" texuniform="true"/>
    <material name="hull" rgba="0.95 0.75 0.10 1"/>
    <material name="skirt" rgba="0.15 0.15 0.15 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="0 0 1" material="grid"/>
    <body name="hull">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_y" type="slide" axis="0 1 0"/>
      <joint name="root_yaw" type="hinge" axis="0 0 1" damping="0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <geom name="skirt" type="ellipsoid" size="1.6 1.0 0.25" pos="0 0 0.25" mass="0" material="skirt"/>
      <geom name="deck" type="box" size="1.1 0.6 0.2" pos="0 0 0.55" mass="0" material="hull"/>
      <geom name="fan" type="cylinder" size="0.45 0.08" pos="-0.9 0 0.95" euler="0 1.5707963 0" mass="0" material="skirt"/>
      <site name="center" pos="0 0 0" size="0.1"/>
    </body>
  </worldbody>
  <actuator>
    <general name="surge" site="center" gear="1 0 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <general name="sway" site="center" gear="0 1 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <motor name="yaw_torque" joint="root_yaw" gear="1" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
