<!-- Standard 1-trailer, thesis eq. (4.13) (its printed sin(x4 - x5) read as sin(x3 - x4)):
     x = (x1, x2, x3, x4) = (tractor axle x, tractor axle y, tractor heading, trailer heading).
     The tractor is a unicycle: drive and no-slip servos on its axle site, input
     u = x3' a yaw-rate servo. The trailer is hitched at the tractor's axle centre
     (hinge "hitch", so x4 = root_yaw + hitch) and kept from slipping by a servo on
     its own axle site, a distance L behind; the output y is that site.
     models.physics scales the geometry to L and writes gains, targets and limits. -->
<mujoco model="trailer">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="5 5" texuniform="true"/>
    <material name="tractor" rgba="0.15 0.55 0.25 1"/>
    <material name="trailer" rgba="0.85 0.85 0.80 1"/>
    <material name="tyre" rgba="0.10 0.10 0.10 1"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 100" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="0 0 1" material="grid"/>
    <body name="tractor">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_y" type="slide" axis="0 1 0"/>
      <joint name="root_yaw" type="hinge" axis="0 0 1"/>
      <geom name="tractor" type="box" size="3.5 2.5 1.2" pos="2 0 2" mass="8000" material="tractor"/>
      <geom name="tractor_left_wheel" type="cylinder" size="1 0.3" pos="0 2.8 1" euler="1.5707963 0 0" mass="0" material="tyre"/>
      <geom name="tractor_right_wheel" type="cylinder" size="1 0.3" pos="0 -2.8 1" euler="1.5707963 0 0" mass="0" material="tyre"/>
      <site name="tractor_axle" pos="0 0 0" size="0.4"/>
      <body name="trailer" pos="0 0 0">
        <joint name="hitch" type="hinge" axis="0 0 1"/>
        <geom name="drawbar" type="capsule" size="0.2" fromto="0 0 1.5 -7 0 1.5" mass="0" material="trailer"/>
        <geom name="trailer" type="box" size="3 2.2 1.2" pos="-10 0 2.2" mass="4000" material="trailer"/>
        <geom name="trailer_left_wheel" type="cylinder" size="1 0.3" pos="-10 2.6 1" euler="1.5707963 0 0" mass="0" material="tyre"/>
        <geom name="trailer_right_wheel" type="cylinder" size="1 0.3" pos="-10 -2.6 1" euler="1.5707963 0 0" mass="0" material="tyre"/>
        <site name="trailer_axle" pos="-10 0 0" size="0.4"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="drive" site="tractor_axle" gear="1 0 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <general name="tractor_no_slip" site="tractor_axle" gear="0 1 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <general name="trailer_no_slip" site="trailer_axle" gear="0 1 0 0 0 0" biastype="affine" gainprm="0" biasprm="0 0 -1"/>
    <velocity name="yaw_rate" joint="root_yaw" kv="1" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
