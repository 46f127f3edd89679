<!--
  The finger-pointing world of chapter 7 (Dong 2016, lines 1428-1620; Schmidt 2002): a dark
  screen, a white fixation point in its centre, two target places on a rising diagonal in
  opposite quadrants, and a finger the agent drives with two forces.  Its own scene (it
  includes neither scene.xml nor arm.xml); one tick = one physics step = 1 ms, as in the
  other worlds.

  Frame: the screen is the plane z = 0, x to the right, y up the screen (metres); the
  fixation point is at the origin.  The plane is horizontal and the finger has no degree of
  freedom along z, so gravity does nothing to it.

  Places (sites ur and dl): up-right at (+d/sqrt2, +d/sqrt2) and down-left at (-d/sqrt2,
  -d/sqrt2), d = 0.10 m from the fixation.  The distance is our choice: the chapter gives
  none (only that the targets lie in opposite quadrants on a rising diagonal, and that the
  finger has arrived within 10 mm of its target, which is the experimenter's criterion,
  sim.experimenter.PrimingTrials.arrival).  What the screen shows (disks, rings) is the
  experimenter's: sim.finger_world.FingerWorld.show; the sites only mark the places.

  Finger: a sphere of 5 mm radius and 0.05 kg on two slide joints, finger_x and finger_y,
  with viscous damping 2 N s/m each: under a constant force F its speed follows
  F/b (1 - exp(-t/tau)) with tau = m/b = 25 ms, and F/b is its top speed.  No contacts
  (contype and conaffinity 0): nothing on the screen is touched.

  Motor: one actuator along the diagonal (a site transmission whose gear is the unit vector
  from the fixation to ur; sim.finger_world checks it is).  The agent's motors force_ur and
  force_dl (N, each >= 0) pull toward their places; the world sends their difference,
  force_ur - force_dl, to this actuator, clipped to the movement's maximal total force, which
  the agent sets (motor force_limit; the SMS's is 1.2 N, a top speed of 1.2 / 2 = 0.6 m/s, a
  little more for a movement that has gone the wrong way), and never more than the ctrlrange,
  2 N: the finger's strongest (chosen; the chapter limits the total force, and so the speed,
  without giving a number).  sim.finger_world reads the ctrlrange from the compiled model.
-->
<mujoco model="point">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <visual>
    <global offwidth="800" offheight="600"/>
  </visual>

  <worldbody>
    <light pos="0 0 1" dir="0 0 -1"/>
    <geom name="screen" type="plane" size="0.2 0.2 0.01" contype="0" conaffinity="0" rgba="0.05 0.05 0.05 1"/>
    <site name="fixation" pos="0 0 0" size="0.003" rgba="1 1 1 1"/>
    <site name="ur" pos="0.07071067811865476 0.07071067811865476 0" size="0.004" rgba="0.5 0.5 0.5 0.5"/>
    <site name="dl" pos="-0.07071067811865476 -0.07071067811865476 0" size="0.004" rgba="0.5 0.5 0.5 0.5"/>
    <body name="finger" pos="0 0 0.005">
      <joint name="finger_x" type="slide" axis="1 0 0" damping="2"/>
      <joint name="finger_y" type="slide" axis="0 1 0" damping="2"/>
      <geom name="finger" type="sphere" size="0.005" mass="0.05" contype="0" conaffinity="0" rgba="0.9 0.8 0.1 1"/>
      <site name="finger" size="0.001"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="diagonal" site="finger" gear="0.7071067811865476 0.7071067811865476 0 0 0 0" ctrlrange="-2 2"/>
  </actuator>
</mujoco>
