<!-- Rear-wheel-drive car (kinematic bicycle), thesis eq. (4.6):
     x = (x1, x2, x3, x4) = (rear axle x, rear axle y, heading, steering angle).
     Drive at speed v and rear no-slip are velocity servos on the rear axle site;
     front no-slip acts on the front axle site, which turns with the steered wheel,
     so the yaw rate v tan(x4) / l emerges. Input u = x4' is a steering-rate servo.
     models.physics scales the geometry to the wheelbase l and writes gains, targets
     and limits from the parameters; the numbers here are placeholders for l = 15 m. -->
<mujoco model="car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="5 5" texuniform="true"/>
    <material name="body" rgba="0.80 0.20 0.15 1"/>
    <material name="tyre" rgba="0.10 0.10 0.10 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 50" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="0 0 1" material="grid"/>
    <body name="chassis">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_y" type="slide" axis="0 1 0"/>
      <joint name="root_yaw" type="hinge" axis="0 0 1"/>
      <geom name="chassis" type="box" size="9 2.6 1.0" pos="7.5 0 2.2" mass="1500" material="body"/>
      <geom name="rear_left_wheel" type="cylinder" size="1.2 0.45" pos="0 3.3 1.2" euler="1.5707963 0 0" mass="0" material="tyre"/>
      <geom name="rear_right_wheel" type="cylinder" size="1.2 0.45" pos="0 -3.3 1.2" euler="1.5707963 0 0" mass="0" material="tyre"/>
      <site name="rear_axle" pos="0 0 0" size="0.3"/>
      <body name="front_axle" pos="15 0 0">
        <joint name="steer" type="hinge" axis="0 0 1" range="-1.4 1.4"/>
        <inertial pos="0 0 0" mass="20" diaginertia="1 1 1"/>
        <geom name="front_left_wheel" type="cylinder" size="1.2 0.45" pos="0 3.3 1.2" euler="1.5707963 0 0" mass="0" material="tyre"/>
        <geom name="front_right_wheel" type="cylinder" size="1.2 0.45" pos="0 -3.3 1.2" euler="1.5707963 0 0" mass="0" material="tyre"/>
        <site name="front_axle" pos="0 0 0" size="0.3"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="drive" site="rear_axle" gear="1 0 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <general name="rear_no_slip" site="rear_axle" gear="0 1 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <general name="front_no_slip" site="front_axle" gear="0 1 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <velocity name="steer_rate" joint="steer" kv="1" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
