<!--
  youBot-like arm restricted to the vertical x-z plane (Daqi Dong, ch. 4).

  Convention (the SMS kinematics rely on it): with every joint at 0 the arm
  points straight up (+z); joint1..joint3 are hinges about +y, so a positive
  angle pitches the following links forward toward +x.  Hence the hand points
  straight down exactly when joint1 + joint2 + joint3 = pi (Eq. 1), and with
  a1 = joint1, a3 = joint3:
      Distance = arm1L*sin(a1) + arm2L*sin(a3)   (x of joint3 - x of joint1, Eq. 2)
      Height   = arm1L*cos(a1) - arm2L*cos(a3)   (z of joint3 - z of joint1, Eq. 6)
  arm1L = 0.155 m (joint1 -> joint2), arm2L = 0.135 m (joint2 -> joint3),
  joint3 -> fingertip = 0.200 m; joint1 sits at (0.033, 0, 0.19), 0.19 m
  above the floor the base stands on.

  joint1 is lower than the hand is long, so joint3 stands above joint1
  (Height > 0) wherever the fingertips are above z = -0.01 m: everywhere
  the hand can go.  The text needs that: Height is "the vertical distance
  between joint1 and joint3" (Eq. 6, line 850), and moving "forward and
  slightly down" makes it "slightly decrease" by Height' = 0.95 Height
  (Eq. 8-9, lines 852-857), "going forward and slightly downward to skim
  the surface" (line 916).  Scaling Height by 0.95 lowers joint3 (and the
  vertical hand with it) only if Height is positive; with joint1 higher
  than joint3 the same move lifts the hand.  Here a forward-down step
  lowers the tips 0.5 mm with the tips on the floor (Height 0.01 m), 1.5 mm
  with them 2 cm up, 3 mm 5 cm up: slightly.  (With joint1 0.2 m up or
  higher Height <= 0 at the floor, where the move then goes level or up.)
  joint1 still leans forward (0 < a1 < pi/2) over the grip workspace in
  front of the robot (fingertips at x 0.18-0.30 m, z 0-0.10 m), so the
  Distance-keeping (Eq. 3, singular at a1 = pi/2) and Height-keeping
  (Eq. 7, singular at a1 = 0) moves are well conditioned near the floor (a
  forward-down step there moves joint2 up to 0.08 rad).  The fingertips
  reach the floor up to x = 0.32 m.  joint0 (vertical) and
  joint4 (wrist roll) exist but are held at 0 by equality constraints and
  are never commanded.

  Hand frame (body arm4, and arm3): local +z runs along the arm away from
  joint3 (world -z when the hand points down); local -x is "ahead of the
  hand" (world +x when the hand points down); the gripping axis is y.

  Gripper: two symmetric slide joints; each joint value is the distance of a
  finger's inner face from the hand axis, so aperture = q_left + q_right.
  Joint ranges fix the closed gap (2 * 0.002 = 0.004 m) and the maximum
  aperture (2 * 0.0328 = 0.0656 m).

  Collision: arm geoms have contype 2 / conaffinity 1, so they collide with the
  world (contype 1) but never with each other.
-->
<mujoco model="youbot_arm">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="youbot">
      <joint type="hinge" axis="0 1 0" damping="0.1" armature="0.005"
             solreflimit="0.004 1" solimplimit="0.95 0.99 0.001"/>
      <geom contype="2" conaffinity="1" condim="3" friction="1 0.005 0.0001"
            density="0" rgba="0.95 0.55 0.1 1"/>
      <site group="4" rgba="1 0 0 0.5"/>
      <position inheritrange="1"/>
      <default class="youbot_fixed">
        <joint damping="2" armature="0.01"/>
      </default>
      <default class="youbot_finger">
        <joint type="slide" damping="2" armature="0.05"/>
        <geom condim="4" friction="1.2 0.02 0.0001" solref="0.004 1"
              solimp="0.95 0.99 0.001" rgba="0.2 0.2 0.2 1"/>
      </default>
      <default class="youbot_visual">
        <geom contype="0" conaffinity="0" group="1" mass="0"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Robot base: a wheeled platform (the youBot's, 20 kg) standing on the floor,
         free to roll along x, the arm's plane (the arm's forces have no y component,
         so nothing turns it or pushes it sideways).  Nothing holds it in place but its
         wheels: they start rolling once the horizontal push exceeds their dry friction
         (frictionloss 10 N: a rolling resistance of about 0.05 x its weight with the
         arm's, for wheels whose rollers and geared motors turn with it), and roll
         against a light drag (damping 40 N s/m, time constant 0.5 s, a few tenths of a
         newton at the few cm/s it reaches).  The arm's reactions reach it through
         joint0: those of its own accelerations and of the hand's contacts with the
         floor and the object, so its position changes slightly during a grip, and
         from trial to trial.  The platform clears the floor; the wheels (drawn only)
         carry it.  A trial starts wherever the last one left it. -->
    <body name="base" childclass="youbot" pos="0 0 0">
      <joint name="base_x" type="slide" axis="1 0 0" armature="0" damping="40"
             frictionloss="10"/>
      <inertial pos="-0.1 0 0.07" mass="20" diaginertia="0.15 0.2 0.3"/>
      <geom name="base_platform" type="box" pos="-0.1 0 0.075" size="0.15 0.12 0.045"
            rgba="0.3 0.3 0.3 1"/>
      <geom name="wheel_fl" class="youbot_visual" type="cylinder" pos="0.0 0.135 0.03"
            quat="0.7071068 0.7071068 0 0" size="0.03 0.012" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_fr" class="youbot_visual" type="cylinder" pos="0.0 -0.135 0.03"
            quat="0.7071068 0.7071068 0 0" size="0.03 0.012" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_bl" class="youbot_visual" type="cylinder" pos="-0.2 0.135 0.03"
            quat="0.7071068 0.7071068 0 0" size="0.03 0.012" rgba="0.1 0.1 0.1 1"/>
      <geom name="wheel_br" class="youbot_visual" type="cylinder" pos="-0.2 -0.135 0.03"
            quat="0.7071068 0.7071068 0 0" size="0.03 0.012" rgba="0.1 0.1 0.1 1"/>
      <body name="arm0" pos="0 0 0.12">
        <joint name="joint0" class="youbot_fixed" axis="0 0 1"/>
        <geom name="arm0_geom" type="cylinder" pos="0 0 0.035" size="0.045 0.035" mass="0.5"/>
        <!-- joint1 0.07 m above the shoulder's mount: 0.19 m above the floor (see the top). -->
        <body name="arm1" pos="0.033 0 0.07">
          <joint name="joint1" range="-1.2 1.6"/>
          <geom name="arm1_geom" type="capsule" fromto="0 0 0 0 0 0.155" size="0.03" mass="0.3"/>
          <body name="arm2" pos="0 0 0.155">
            <joint name="joint2" range="-0.3 2.8"/>
            <geom name="arm2_geom" type="capsule" fromto="0 0 0 0 0 0.135" size="0.025" mass="0.25"/>
            <body name="arm3" pos="0 0 0.135">
              <joint name="joint3" range="-1.8 1.8"/>
              <geom name="arm3_geom" type="capsule" fromto="0 0 0.01 0 0 0.07" size="0.022" mass="0.1"/>
              <body name="arm4" pos="0 0 0.075">
                <joint name="joint4" class="youbot_fixed" axis="0 0 1"/>
                <!-- Wrist force (Table 2, "Tact (wrist)"): the force the penultimate
                     segment (arm3) exerts on the last one (the hand, with fingers and
                     anything held), at the wrist joint.  Site axes coincide with the
                     world axes when the hand points straight down. -->
                <site name="wrist" pos="0 0 0" quat="0 0 1 0" size="0.01"/>
                <geom name="palm" type="box" pos="0 0 0.0275" size="0.02 0.045 0.0275" mass="0.08"/>
                <geom name="ir_mount" class="youbot_visual" type="capsule"
                      fromto="0.02 0 0.055 0.02 0 0.115" size="0.002" rgba="0.1 0.1 0.9 1"/>
                <!-- Grip centre (between the fingers, 12 mm above the tips) and the
                     two forward-looking IR beams (Table 2, "XIR").  The beams start
                     0.02 m behind the gripper axis and look ahead (local -x). -->
                <site name="grip_center" pos="0 0 0.113" size="0.004"/>
                <site name="ir_lower" pos="0.02 0 0.115" zaxis="-1 0 0" size="0.003"/>
                <site name="ir_upper" pos="0.02 0 0.085" zaxis="-1 0 0" size="0.003"/>
                <body name="finger_left" childclass="youbot_finger" pos="0 0.002 0.055">
                  <joint name="finger_left" axis="0 1 0" ref="0.002" range="0.002 0.0328"/>
                  <geom name="finger_left_geom" type="box" pos="0 0.005 0.0345"
                        size="0.012 0.005 0.0345" mass="0.01"/>
                  <geom name="finger_left_pad" type="box" pos="0 0.005 0.0695"
                        size="0.012 0.003 0.0005" mass="0"/>
                  <!-- Beam between the grippers (Table 2, "Beam"): across to the right
                       finger, 12 mm above the tip. It starts 3 mm inside the left finger
                       (whose own geoms a rangefinder ignores) so that an object pressed
                       against the inner face is still seen; sim/world.py subtracts the inset. -->
                  <site name="beam" pos="0 0.003 0.058" zaxis="0 -1 0" size="0.002"/>
                  <!-- Touch pad on the bottom face of the tip (Table 2, "Tact (touch)"):
                       a thin pad, 1 mm proud of the finger body and 2 mm in from its
                       inner face, so the site senses what the tip is pressed on but
                       not an object squeezed between the inner faces. -->
                  <site name="touch_left" type="box" pos="0 0.005 0.0695"
                        size="0.0125 0.0035 0.002"/>
                  <site name="tip_left" pos="0 0.005 0.07" size="0.002"/>
                </body>
                <body name="finger_right" childclass="youbot_finger" pos="0 -0.002 0.055">
                  <joint name="finger_right" axis="0 -1 0" ref="0.002" range="0.002 0.0328"/>
                  <geom name="finger_right_geom" type="box" pos="0 -0.005 0.0345"
                        size="0.012 0.005 0.0345" mass="0.01"/>
                  <geom name="finger_right_pad" type="box" pos="0 -0.005 0.0695"
                        size="0.012 0.003 0.0005" mass="0"/>
                  <site name="touch_right" type="box" pos="0 -0.005 0.0695"
                        size="0.0125 0.0035 0.002"/>
                  <site name="tip_right" pos="0 -0.005 0.07" size="0.002"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Length of this tendon is the aperture between the inner finger faces. -->
    <fixed name="aperture">
      <joint joint="finger_left" coef="1"/>
      <joint joint="finger_right" coef="1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- joint0 and joint4 act outside the x-z plane: held at 0. -->
    <joint name="hold_joint0" joint1="joint0" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <joint name="hold_joint4" joint1="joint4" solref="0.004 1" solimp="0.95 0.99 0.001"/>
    <!-- Parallel gripper: the fingers move symmetrically. -->
    <joint name="finger_sync" joint1="finger_right" joint2="finger_left"
           solref="0.004 1" solimp="0.95 0.99 0.001"/>
  </equality>

  <!--
    Servo tuning.  kp/kv make each joint about critically damped: a 0.04 rad
    step of joint3 (Eq. 4, 5, with joint1/joint2 following Eq. 1, 3, 7) is
    tracked to within 2 mrad in 18-19 ms (Distance-keeping) or 23-24 ms
    (Height-keeping, where joint2 moves up to 0.08 rad).  The force
    limits (12 / 8 / 4 N m) are what keeps contacts tame: pressing the tips
    into the floor gives ~40-50 N, not an explosion, and they bound the
    accelerations, hence the inertial loads the wrist force sensor sees
    while the arm moves (~10-17 N in motion, ~1 N at rest).  Joint armature
    (geared-motor rotor inertia) and a stiff joint-limit solref keep the
    1 ms step stable with these gains.
  -->
  <actuator>
    <position name="joint1" class="youbot" joint="joint1" kp="2500" kv="15" forcerange="-12 12"/>
    <position name="joint2" class="youbot" joint="joint2" kp="1500" kv="10" forcerange="-8 8"/>
    <position name="joint3" class="youbot" joint="joint3" kp="700" kv="4.5" forcerange="-4 4"/>
    <!-- Target is the aperture in metres (0 .. 0.0656).  The force limit is
         the squeeze on a held object (6 N per finger, friction 1.2: ~14 N of
         hold against ~0.7 N of weight and the inertial loads of 0.04 rad
         steps).  The finger armature (0.05, the gear train) gives the light
         fingers enough effective mass that the soft joint limit and
         contacts hold against that force (closed gap within 0.2 mm). -->
    <position name="gripper" class="youbot" tendon="aperture" kp="1500" kv="20"
              ctrlrange="0 0.0656" inheritrange="0" forcerange="-6 6"/>
  </actuator>

  <sensor>
    <jointpos name="pos_joint1" joint="joint1"/>
    <jointpos name="pos_joint2" joint="joint2"/>
    <jointpos name="pos_joint3" joint="joint3"/>
    <jointpos name="finger_left" joint="finger_left"/>
    <jointpos name="finger_right" joint="finger_right"/>
    <force name="wrist_force" site="wrist"/>
    <torque name="wrist_torque" site="wrist"/>  <!-- not in the sensor frame (yet) -->
    <touch name="touch_left" site="touch_left"/>
    <touch name="touch_right" site="touch_right"/>
    <rangefinder name="beam" site="beam"/>
    <rangefinder name="ir_upper" site="ir_upper" cutoff="0.3"/>
    <rangefinder name="ir_lower" site="ir_lower" cutoff="0.3"/>
  </sensor>
</mujoco>
