<!--
  The box-pushing world of chapter 6 (Dong 2016, lines 1254-1426, Fig. 21 and 23): a walled
  arena, three movable boxes and a two-wheeled robot.  Its own scene (it includes neither
  scene.xml nor arm.xml); one tick = one physics step = 1 ms, as in the grip worlds.

  Frame: x forward at the start (the robot faces +x), y to its left, z up; the arena is
  centred on the origin.

  Arena: 1.2 m x 1.2 m inside (inner faces at x, y = +-0.6 m), walls 0.02 m thick and
  0.10 m high, fixed (world geoms).

  Initial configuration (Fig. 23, our reading of it): the robot near the west wall, at
  (-0.45, 0), facing east into the field; the three boxes spread ahead of it, none within
  its 0.3 m sensing range at the start:
      box_0 (-0.05,  0.15), box_1 (0.15, -0.20), box_2 (0.35, 0.25)   (centres, m)
  Each box is a 0.08 m cube of 0.2 kg with a free joint.  Box-floor friction 0.4 (the
  contact takes the larger of the two geoms' coefficients): a box needs 0.4 x 0.2 kg x
  9.81 = 0.78 N to slide and stops within a few millimetres once the robot stops pushing.

  Robot (Fig. 21): a cylinder body of radius 0.045 m and height 0.08 m (bottom 5 mm above
  the floor), 0.5 kg, on a free joint.  Two wheels of radius 0.02 m, 8 mm wide, on hinges
  about the body's y axis at y = +-0.04 m (axle track 0.08 m), 0.02 kg each; two passive
  frictionless casters (spheres of 8 mm radius, condim 1) fore and aft at x = +-0.032 m
  keep it standing; its centre of mass is low, 5 mm above the axle.  Wheel-floor friction
  1.0 (priority 1: the wheel's own coefficient, whatever the floor's).
  Motors left_wheel and right_wheel are velocity servos (target wheel speed, rad/s, within
  +-30): kv 0.05 N m s/rad, torque limited to +-0.03 N m (1.5 N at each rim, 3 N in all:
  four times what a box needs to slide, below the wheels' traction, and low enough that
  pressing the bumper against a wall does not tip the robot back onto its rear caster and
  make the bump sensor chatter).  Positive speeds roll forward.  Over one agent step of 50
  ticks (sim.push_world.COMMANDS, measured in tests/sim/test_sim_push.py): (10, 10) rad/s
  advances 1.0 cm, (-9.3, 9.3) turns 13 degrees left in place, (-16, 16) 22 degrees; the
  first step from rest does less (the robot first gets up to speed).

  Sensors (the chapter's table, lines 1275-1280):
    - eight distance sensors, orthogonal: four facing forward from the front plane
      x = 0.045 m at y = 0.03, 0.01, -0.01, -0.03 (front_left, front_center_left,
      front_center_right, front_right), two facing left from y = 0.045 m at x = 0.02,
      -0.02 (left_front, left_back), two facing right likewise (right_front, right_back),
      all 0.06 m above the floor.  A MuJoCo rangefinder is a single ray, so each sensor is
      a fan of five rays at -7.5, -3.75, 0, 3.75, 7.5 degrees about its axis (a 15 degree
      field of view) and reads the nearest hit (sim.push_world); range 0.3 m (cutoff).
      Rays ignore the robot's own body (MuJoCo excludes the site's body).
    - a bump sensor: a bumper plate on the front (protruding 6 mm ahead of the body,
      0.06 m wide, from 0.02 to 0.05 m above the floor) with a touch site around it;
      it reads 1 above 0.01 N.
    - the stuck sensor needs no MJCF part: it compares the body's pose between frames.
-->
<mujoco model="push">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <visual>
    <global offwidth="800" offheight="600"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.8 0.8 0.8" rgb2="0.65 0.65 0.65"/>
    <material name="grid" texture="grid" texrepeat="12 12"/>
  </asset>

  <default>
    <default class="arena">
      <geom contype="1" conaffinity="1" condim="3" friction="0.4 0.005 0.0001" rgba="0.5 0.5 0.55 1"/>
    </default>
    <default class="box">
      <geom type="box" size="0.04 0.04 0.04" mass="0.2" contype="1" conaffinity="1" condim="3"
            friction="0.4 0.005 0.0001" rgba="0.8 0.5 0.2 1"/>
    </default>
    <default class="robot">
      <geom contype="1" conaffinity="1" condim="3" friction="0.3 0.005 0.0001" rgba="0.2 0.3 0.8 1"/>
      <joint damping="0.0001" armature="0.00001"/>
      <site group="4" rgba="1 0 0 0.5"/>
      <default class="wheel">
        <geom type="cylinder" size="0.02 0.004" mass="0.02" priority="1" condim="3"
              friction="1 0.005 0.0001" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="caster">
        <geom type="sphere" size="0.008" mass="0.005" priority="1" condim="1" rgba="0.6 0.6 0.6 1"/>
      </default>
      <default class="ray">
        <site type="sphere" size="0.002"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 -0.3 2" dir="0 0.15 -1" directional="true"/>
    <camera name="top" pos="0 0 2.2" xyaxes="1 0 0 0 1 0"/>
    <geom name="floor" class="arena" type="plane" size="0.7 0.7 0.05" material="grid"/>
    <geom name="wall_north" class="arena" type="box" pos="0 0.61 0.05" size="0.62 0.01 0.05"/>
    <geom name="wall_south" class="arena" type="box" pos="0 -0.61 0.05" size="0.62 0.01 0.05"/>
    <geom name="wall_east" class="arena" type="box" pos="0.61 0 0.05" size="0.01 0.6 0.05"/>
    <geom name="wall_west" class="arena" type="box" pos="-0.61 0 0.05" size="0.01 0.6 0.05"/>

    <body name="box_0" pos="-0.05 0.15 0.04"><freejoint name="box_0"/><geom name="box_0" class="box"/></body>
    <body name="box_1" pos="0.15 -0.2 0.04"><freejoint name="box_1"/><geom name="box_1" class="box"/></body>
    <body name="box_2" pos="0.35 0.25 0.04"><freejoint name="box_2"/><geom name="box_2" class="box"/></body>

    <body name="robot" childclass="robot" pos="-0.45 0 0.045">
      <freejoint name="robot"/>
      <!-- 0.5 kg with its centre of mass low (batteries and motors at the axle's height, 5 mm above it):
           a high one would let the wheels' reaction pitch the body up and lift them off the floor. -->
      <inertial pos="0 0 -0.02" mass="0.5" diaginertia="0.00052 0.00052 0.00051"/>
      <geom name="chassis" type="cylinder" size="0.045 0.04"/>
      <geom name="bumper" type="box" pos="0.048 0 -0.01" size="0.003 0.03 0.015" rgba="0.9 0.1 0.1 1"/>
      <site name="bumper" type="box" pos="0.048 0 -0.01" size="0.006 0.034 0.018"/>
      <geom name="caster_front" class="caster" pos="0.032 0 -0.037"/>
      <geom name="caster_back" class="caster" pos="-0.032 0 -0.037"/>
      <body name="wheel_left" pos="0 0.04 -0.025">
        <joint name="left_wheel" type="hinge" axis="0 1 0"/>
        <geom name="wheel_left" class="wheel" zaxis="0 1 0"/>
      </body>
      <body name="wheel_right" pos="0 -0.04 -0.025">
        <joint name="right_wheel" type="hinge" axis="0 1 0"/>
        <geom name="wheel_right" class="wheel" zaxis="0 1 0"/>
      </body>
      <site name="ray_front_left_0" class="ray" pos="0.045 0.03 0.015" zaxis="0.991445 -0.130526 0"/>
      <site name="ray_front_left_1" class="ray" pos="0.045 0.03 0.015" zaxis="0.997859 -0.065403 0"/>
      <site name="ray_front_left_2" class="ray" pos="0.045 0.03 0.015" zaxis="1 0 0"/>
      <site name="ray_front_left_3" class="ray" pos="0.045 0.03 0.015" zaxis="0.997859 0.065403 0"/>
      <site name="ray_front_left_4" class="ray" pos="0.045 0.03 0.015" zaxis="0.991445 0.130526 0"/>
      <site name="ray_front_center_left_0" class="ray" pos="0.045 0.01 0.015" zaxis="0.991445 -0.130526 0"/>
      <site name="ray_front_center_left_1" class="ray" pos="0.045 0.01 0.015" zaxis="0.997859 -0.065403 0"/>
      <site name="ray_front_center_left_2" class="ray" pos="0.045 0.01 0.015" zaxis="1 0 0"/>
      <site name="ray_front_center_left_3" class="ray" pos="0.045 0.01 0.015" zaxis="0.997859 0.065403 0"/>
      <site name="ray_front_center_left_4" class="ray" pos="0.045 0.01 0.015" zaxis="0.991445 0.130526 0"/>
      <site name="ray_front_center_right_0" class="ray" pos="0.045 -0.01 0.015" zaxis="0.991445 -0.130526 0"/>
      <site name="ray_front_center_right_1" class="ray" pos="0.045 -0.01 0.015" zaxis="0.997859 -0.065403 0"/>
      <site name="ray_front_center_right_2" class="ray" pos="0.045 -0.01 0.015" zaxis="1 0 0"/>
      <site name="ray_front_center_right_3" class="ray" pos="0.045 -0.01 0.015" zaxis="0.997859 0.065403 0"/>
      <site name="ray_front_center_right_4" class="ray" pos="0.045 -0.01 0.015" zaxis="0.991445 0.130526 0"/>
      <site name="ray_front_right_0" class="ray" pos="0.045 -0.03 0.015" zaxis="0.991445 -0.130526 0"/>
      <site name="ray_front_right_1" class="ray" pos="0.045 -0.03 0.015" zaxis="0.997859 -0.065403 0"/>
      <site name="ray_front_right_2" class="ray" pos="0.045 -0.03 0.015" zaxis="1 0 0"/>
      <site name="ray_front_right_3" class="ray" pos="0.045 -0.03 0.015" zaxis="0.997859 0.065403 0"/>
      <site name="ray_front_right_4" class="ray" pos="0.045 -0.03 0.015" zaxis="0.991445 0.130526 0"/>
      <site name="ray_left_front_0" class="ray" pos="0.02 0.045 0.015" zaxis="0.130526 0.991445 0"/>
      <site name="ray_left_front_1" class="ray" pos="0.02 0.045 0.015" zaxis="0.065403 0.997859 0"/>
      <site name="ray_left_front_2" class="ray" pos="0.02 0.045 0.015" zaxis="0 1 0"/>
      <site name="ray_left_front_3" class="ray" pos="0.02 0.045 0.015" zaxis="-0.065403 0.997859 0"/>
      <site name="ray_left_front_4" class="ray" pos="0.02 0.045 0.015" zaxis="-0.130526 0.991445 0"/>
      <site name="ray_left_back_0" class="ray" pos="-0.02 0.045 0.015" zaxis="0.130526 0.991445 0"/>
      <site name="ray_left_back_1" class="ray" pos="-0.02 0.045 0.015" zaxis="0.065403 0.997859 0"/>
      <site name="ray_left_back_2" class="ray" pos="-0.02 0.045 0.015" zaxis="0 1 0"/>
      <site name="ray_left_back_3" class="ray" pos="-0.02 0.045 0.015" zaxis="-0.065403 0.997859 0"/>
      <site name="ray_left_back_4" class="ray" pos="-0.02 0.045 0.015" zaxis="-0.130526 0.991445 0"/>
      <site name="ray_right_front_0" class="ray" pos="0.02 -0.045 0.015" zaxis="-0.130526 -0.991445 0"/>
      <site name="ray_right_front_1" class="ray" pos="0.02 -0.045 0.015" zaxis="-0.065403 -0.997859 0"/>
      <site name="ray_right_front_2" class="ray" pos="0.02 -0.045 0.015" zaxis="0 -1 0"/>
      <site name="ray_right_front_3" class="ray" pos="0.02 -0.045 0.015" zaxis="0.065403 -0.997859 0"/>
      <site name="ray_right_front_4" class="ray" pos="0.02 -0.045 0.015" zaxis="0.130526 -0.991445 0"/>
      <site name="ray_right_back_0" class="ray" pos="-0.02 -0.045 0.015" zaxis="-0.130526 -0.991445 0"/>
      <site name="ray_right_back_1" class="ray" pos="-0.02 -0.045 0.015" zaxis="-0.065403 -0.997859 0"/>
      <site name="ray_right_back_2" class="ray" pos="-0.02 -0.045 0.015" zaxis="0 -1 0"/>
      <site name="ray_right_back_3" class="ray" pos="-0.02 -0.045 0.015" zaxis="0.065403 -0.997859 0"/>
      <site name="ray_right_back_4" class="ray" pos="-0.02 -0.045 0.015" zaxis="0.130526 -0.991445 0"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_wheel" joint="left_wheel" kv="0.05" ctrlrange="-30 30" forcerange="-0.03 0.03"/>
    <velocity name="right_wheel" joint="right_wheel" kv="0.05" ctrlrange="-30 30" forcerange="-0.03 0.03"/>
  </actuator>

  <sensor>
    <touch name="bumper" site="bumper"/>
    <rangefinder name="ray_front_left_0" site="ray_front_left_0" cutoff="0.3"/>
    <rangefinder name="ray_front_left_1" site="ray_front_left_1" cutoff="0.3"/>
    <rangefinder name="ray_front_left_2" site="ray_front_left_2" cutoff="0.3"/>
    <rangefinder name="ray_front_left_3" site="ray_front_left_3" cutoff="0.3"/>
    <rangefinder name="ray_front_left_4" site="ray_front_left_4" cutoff="0.3"/>
    <rangefinder name="ray_front_center_left_0" site="ray_front_center_left_0" cutoff="0.3"/>
    <rangefinder name="ray_front_center_left_1" site="ray_front_center_left_1" cutoff="0.3"/>
    <rangefinder name="ray_front_center_left_2" site="ray_front_center_left_2" cutoff="0.3"/>
    <rangefinder name="ray_front_center_left_3" site="ray_front_center_left_3" cutoff="0.3"/>
    <rangefinder name="ray_front_center_left_4" site="ray_front_center_left_4" cutoff="0.3"/>
    <rangefinder name="ray_front_center_right_0" site="ray_front_center_right_0" cutoff="0.3"/>
    <rangefinder name="ray_front_center_right_1" site="ray_front_center_right_1" cutoff="0.3"/>
    <rangefinder name="ray_front_center_right_2" site="ray_front_center_right_2" cutoff="0.3"/>
    <rangefinder name="ray_front_center_right_3" site="ray_front_center_right_3" cutoff="0.3"/>
    <rangefinder name="ray_front_center_right_4" site="ray_front_center_right_4" cutoff="0.3"/>
    <rangefinder name="ray_front_right_0" site="ray_front_right_0" cutoff="0.3"/>
    <rangefinder name="ray_front_right_1" site="ray_front_right_1" cutoff="0.3"/>
    <rangefinder name="ray_front_right_2" site="ray_front_right_2" cutoff="0.3"/>
    <rangefinder name="ray_front_right_3" site="ray_front_right_3" cutoff="0.3"/>
    <rangefinder name="ray_front_right_4" site="ray_front_right_4" cutoff="0.3"/>
    <rangefinder name="ray_left_front_0" site="ray_left_front_0" cutoff="0.3"/>
    <rangefinder name="ray_left_front_1" site="ray_left_front_1" cutoff="0.3"/>
    <rangefinder name="ray_left_front_2" site="ray_left_front_2" cutoff="0.3"/>
    <rangefinder name="ray_left_front_3" site="ray_left_front_3" cutoff="0.3"/>
    <rangefinder name="ray_left_front_4" site="ray_left_front_4" cutoff="0.3"/>
    <rangefinder name="ray_left_back_0" site="ray_left_back_0" cutoff="0.3"/>
    <rangefinder name="ray_left_back_1" site="ray_left_back_1" cutoff="0.3"/>
    <rangefinder name="ray_left_back_2" site="ray_left_back_2" cutoff="0.3"/>
    <rangefinder name="ray_left_back_3" site="ray_left_back_3" cutoff="0.3"/>
    <rangefinder name="ray_left_back_4" site="ray_left_back_4" cutoff="0.3"/>
    <rangefinder name="ray_right_front_0" site="ray_right_front_0" cutoff="0.3"/>
    <rangefinder name="ray_right_front_1" site="ray_right_front_1" cutoff="0.3"/>
    <rangefinder name="ray_right_front_2" site="ray_right_front_2" cutoff="0.3"/>
    <rangefinder name="ray_right_front_3" site="ray_right_front_3" cutoff="0.3"/>
    <rangefinder name="ray_right_front_4" site="ray_right_front_4" cutoff="0.3"/>
    <rangefinder name="ray_right_back_0" site="ray_right_back_0" cutoff="0.3"/>
    <rangefinder name="ray_right_back_1" site="ray_right_back_1" cutoff="0.3"/>
    <rangefinder name="ray_right_back_2" site="ray_right_back_2" cutoff="0.3"/>
    <rangefinder name="ray_right_back_3" site="ray_right_back_3" cutoff="0.3"/>
    <rangefinder name="ray_right_back_4" site="ray_right_back_4" cutoff="0.3"/>
  </sensor>
</mujoco>
