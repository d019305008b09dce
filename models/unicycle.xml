<!-- Kinematic unicycle, thesis eq. (4.1): x = (x1, x2, x3) = (axle x, axle y, heading).
     Planar joints carry the state. The constant-speed and no-slip constraints are
     velocity servos on the axle site in the body frame; the input u = x3' is a
     yaw-rate servo. Servo gains, the speed target and the input limit are written
     by models.physics from the vehicle's parameters; the numbers here are placeholders. -->
<mujoco model="unicycle">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>
    <material name="body" rgba="0.15 0.45 0.80 1"/>
    <material name="tyre" rgba="0.10 0.10 0.10 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 20" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="0 0 1" material="grid"/>
    <body name="unicycle">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_y" type="slide" axis="0 1 0"/>
      <joint name="root_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="10" diaginertia="0.3 0.3 0.3"/>
      <geom name="wheel" type="cylinder" size="0.25 0.04" pos="0 0 0.25" euler="1.5707963 0 0" material="tyre"/>
      <geom name="heading" type="box" size="0.2 0.03 0.02" pos="0.2 0 0.5" material="body"/>
      <site name="axle" pos="0 0 0" size="0.05"/>
    </body>
  </worldbody>
  <actuator>
    <general name="drive" site="axle" gear="1 0 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <general name="no_slip" site="axle" gear="0 1 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <velocity name="yaw_rate" joint="root_yaw" kv="1" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
