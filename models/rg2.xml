<!--
  OnRobot RG2 two-finger gripper for MuJoCo 2.2.2. Standalone: loads on its own (the gripper
  then hangs welded to the world). A scene inserts body rg2_base into the arm's flange body and
  copies <default>, <asset>, <equality> and <actuator> from this file.

  Frame of rg2_base = the flange frame (UR tool0): z is the approach axis, pointing away from
  the flange; the fingers close along y; x is across the finger width.
  Units: m, kg, rad (compiler angle="radian": a scene that merges this file must use radians).

  Recommended physics options for any scene with this gripper (the scene builder copies them):
    <option timestep="0.002" integrator="Euler" cone="elliptic" impratio="10"/>
  - timestep 2 ms: the upper end of the 1-2 ms that stable friction grasps need; half the cost
    of 1 ms on the CI machines, and the pad contact time constant (solref 0.004) is then exactly
    2 timesteps, the smallest MuJoCo accepts. The grasp test passes at 1 ms as well.
  - Euler: MuJoCo's Euler integrates joint damping implicitly, which is all the stiff parts of
    this model need (the arm's servo damping, the finger damping); the gripper controller's
    explicit velocity loop is kept well inside Euler's stability bound. "implicit" also works
    but costs the Coriolis derivatives every step for no gain at these speeds.
  - cone elliptic + impratio 10: friction is a true cone and the friction forces are made ten
    times stiffer than the normal ones, so a held object does not creep out of the pads.
  - condim 4 on the pads (sliding + torsional friction): a single contact on a cylinder can then
    resist the object turning about the grasp axis; rolling friction (condim 6) is not needed.
  - pad friction 0.245: the coefficient the OnRobot RG2 datasheet implies for its rated
    friction-grip payload, 2 kg held by two pads at the maximum 40 N:
    mu = 2 kg * 9.81 m/s^2 / (2 * 40 N) = 0.245 (sim/contact_material.h). Torsional
    0.245 * 0.0083 m (uniform pressure over the disc inscribed in the 25 mm pad), rolling
    0.0001 m. solref 0.004 1 with solimp 0.99 0.999 0.001 (hard contact: MuJoCo's soft
    contacts sink deeper into light objects; with these values a 10 g box under 40 N sinks
    0.3 mm per side, a 0.5 kg box 0.01 mm).
  The pads carry priority="1", so their friction, condim, solref and solimp win over the
  rack's. Against objects a scene must not rely on MuJoCo's rules (equal priority: the larger
  friction wins; solmix does not mix friction in 2.2.2): the scene builder adds an explicit
  <contact><pair> per pad and object with friction min(0.245, the object's coefficient), which
  replaces the dynamic contact of that geom pair (sim/contact_material.h). The slip test
  (tests/sim/rg2_grasp_test.cc, Rg2Gripper.SlipLoadMatchesFriction) measures the slip load
  against mu * 2 * F at 5, 20 and 40 N.

  Collision bits (same scheme as ur10.xml): robot (arm and gripper) contype=1 conaffinity=2,
  world (table, rack, bin, objects) contype=2 conaffinity=3. Gripper parts never touch each
  other or the arm; they touch the world. Groups: 2 = visual, 3 = collision (hidden).

  Linkage. The real fingers are a parallelogram linkage: the pads stay parallel to z but move on
  an arc, so the depth of the pad centres changes with the opening. Modelled as, per finger:
  a hinge on the base (rg2_*_finger_joint, about -x for the left finger and +x for the right
  one, so a positive angle opens) carrying a link of length L = 0.055, and at the link end the
  pad body with a second hinge (rg2_*_pad_joint) held at minus the finger angle by a joint
  equality (polycoef 0 -1 0 0 0), so the pad only translates: a parallelogram. A third equality
  makes the right finger mirror the left one (the real fingers are geared together).
  Geometry (*unverified*: chosen so the pad faces span 0-110 mm with the links vertical at mid
  opening, not measured on a real RG2):
    pivots at y = +-0.035, z = 0.135; link L = 0.055; hinge angle theta in [-pi/6, pi/6];
    pad face 0.0075 inward of the link end, pad centre 0.020 below it;
    opening(theta) = 2 (0.035 - 0.0075 + L sin(theta)) = 0.055 + 0.110 sin(theta);
    pad-centre depth(theta) = 0.135 + L cos(theta) + 0.020 (0.2026 m at 0 and 110 mm, 0.210 m
    at 55 mm).
  sim/rg2_model.h has the same numbers in closed form; tests/sim/rg2_grasp_test.cc checks one
  against the other. Sites rg2_left_pad and rg2_right_pad sit at the centres of the pad contact
  faces; the tool centre point (TCP) is their midpoint, it is not a fixed site.

  Actuators: motors (torque) on the finger hinges; pb::Rg2Controller (sim/rg2_model.h) turns a
  commanded opening and grip force (3-40 N) into the two torques (force * L cos(theta)).
  Mass about 0.67 kg in all (*unverified*; the datasheet value is about 0.65-0.8 kg).
-->
<mujoco model="rg2">
  <compiler angle="radian"/>
  <option timestep="0.002" integrator="Euler" cone="elliptic" impratio="10"/>

  <default>
    <default class="rg2">
      <joint type="hinge" damping="0.01"/>
      <motor ctrllimited="true" ctrlrange="-3 3"/>
      <site group="4" size="0.003" rgba="1 0.5 0 1"/>
      <default class="rg2_visual">
        <geom type="box" group="2" contype="0" conaffinity="0" material="rg2_white"/>
      </default>
      <default class="rg2_collision">
        <geom type="box" group="3" contype="1" conaffinity="2" condim="3" friction="0.6 0.005 0.0001"
              rgba="0.9 0.3 0.3 0.4"/>
        <!-- Finger pads: the datasheet-implied friction (see the header), torsional friction,
             stiff contact. Against objects the scene's explicit pairs apply instead. -->
        <default class="rg2_pad">
          <geom condim="4" friction="0.245 0.002 0.0001" priority="1"
                solref="0.004 1" solimp="0.99 0.999 0.001"/>
        </default>
      </default>
      <default class="rg2_finger">
        <joint limited="true" range="-0.5235987755982988 0.5235987755982988" armature="0.002"/>
      </default>
      <default class="rg2_pad_hinge">
        <joint limited="false" armature="0.0005"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="rg2_white" rgba="0.90 0.90 0.88 1" specular="0.3" shininess="0.3"/>
    <material name="rg2_dark" rgba="0.22 0.23 0.25 1" specular="0.3" shininess="0.3"/>
    <material name="rg2_alu" rgba="0.66 0.68 0.70 1" specular="0.5" shininess="0.5"/>
    <material name="rg2_rubber" rgba="0.08 0.08 0.08 1" specular="0.1" shininess="0.1"/>
  </asset>

  <worldbody>
    <body name="rg2_base" childclass="rg2">
      <inertial pos="0 0 0.07" mass="0.55" diaginertia="0.001021 0.000833 0.000399"/>
      <geom class="rg2_visual" name="rg2_mount" type="cylinder" fromto="0 0 0 0 0 0.012" size="0.038"
            material="rg2_dark"/>
      <geom class="rg2_visual" name="rg2_housing" pos="0 0 0.07" size="0.024 0.04 0.058"/>
      <geom class="rg2_visual" name="rg2_side_plate_px" pos="0.0245 0 0.075" size="0.001 0.034 0.045"
            material="rg2_dark"/>
      <geom class="rg2_visual" name="rg2_side_plate_nx" pos="-0.0245 0 0.075" size="0.001 0.034 0.045"
            material="rg2_dark"/>
      <geom class="rg2_visual" name="rg2_fork" pos="0 0 0.133" size="0.018 0.044 0.007"
            material="rg2_dark"/>
      <geom class="rg2_visual" name="rg2_left_boss" type="cylinder" fromto="-0.016 0.035 0.135 0.016 0.035 0.135"
            size="0.007" material="rg2_alu"/>
      <geom class="rg2_visual" name="rg2_right_boss" type="cylinder" fromto="-0.016 -0.035 0.135 0.016 -0.035 0.135"
            size="0.007" material="rg2_alu"/>
      <geom class="rg2_collision" name="rg2_housing_col" pos="0 0 0.07" size="0.025 0.04 0.058"/>
      <geom class="rg2_collision" name="rg2_fork_col" pos="0 0 0.133" size="0.018 0.044 0.007"/>

      <body name="rg2_left_finger" pos="0 0.035 0.135">
        <joint name="rg2_left_finger_joint" class="rg2_finger" axis="-1 0 0"/>
        <inertial pos="0 0 0.0275" mass="0.03" diaginertia="7.7e-6 8.8e-6 1.4e-6"/>
        <geom class="rg2_visual" name="rg2_left_link" pos="0 0 0.0275" size="0.011 0.004 0.0275"
              material="rg2_alu"/>
        <geom class="rg2_collision" name="rg2_left_link_col" pos="0 0 0.0275" size="0.011 0.004 0.0275"/>
        <body name="rg2_left_fingertip" pos="0 0 0.055">
          <joint name="rg2_left_pad_joint" class="rg2_pad_hinge" axis="-1 0 0"/>
          <inertial pos="0 -0.003 0.02" mass="0.03" diaginertia="4.2e-6 5.6e-6 1.8e-6"/>
          <geom class="rg2_visual" name="rg2_left_tip" pos="0 0 0.0175" size="0.0125 0.0045 0.0215"
                material="rg2_alu"/>
          <geom class="rg2_visual" name="rg2_left_rubber" pos="0 -0.006 0.02" size="0.0125 0.0015 0.0175"
                material="rg2_rubber"/>
          <geom class="rg2_pad" name="rg2_left_pad_col" pos="0 -0.003 0.02" size="0.0125 0.0045 0.0175"/>
          <site name="rg2_left_pad" pos="0 -0.0075 0.02"/>
        </body>
      </body>

      <body name="rg2_right_finger" pos="0 -0.035 0.135">
        <joint name="rg2_right_finger_joint" class="rg2_finger" axis="1 0 0"/>
        <inertial pos="0 0 0.0275" mass="0.03" diaginertia="7.7e-6 8.8e-6 1.4e-6"/>
        <geom class="rg2_visual" name="rg2_right_link" pos="0 0 0.0275" size="0.011 0.004 0.0275"
              material="rg2_alu"/>
        <geom class="rg2_collision" name="rg2_right_link_col" pos="0 0 0.0275" size="0.011 0.004 0.0275"/>
        <body name="rg2_right_fingertip" pos="0 0 0.055">
          <joint name="rg2_right_pad_joint" class="rg2_pad_hinge" axis="1 0 0"/>
          <inertial pos="0 0.003 0.02" mass="0.03" diaginertia="4.2e-6 5.6e-6 1.8e-6"/>
          <geom class="rg2_visual" name="rg2_right_tip" pos="0 0 0.0175" size="0.0125 0.0045 0.0215"
                material="rg2_alu"/>
          <geom class="rg2_visual" name="rg2_right_rubber" pos="0 0.006 0.02" size="0.0125 0.0015 0.0175"
                material="rg2_rubber"/>
          <geom class="rg2_pad" name="rg2_right_pad_col" pos="0 0.003 0.02" size="0.0125 0.0045 0.0175"/>
          <site name="rg2_right_pad" pos="0 0.0075 0.02"/>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- Parallelogram: each pad turns back by the finger angle, so it only translates. -->
    <joint name="rg2_left_parallel" joint1="rg2_left_pad_joint" joint2="rg2_left_finger_joint"
           polycoef="0 -1 0 0 0" solref="0.004 1"/>
    <joint name="rg2_right_parallel" joint1="rg2_right_pad_joint" joint2="rg2_right_finger_joint"
           polycoef="0 -1 0 0 0" solref="0.004 1"/>
    <!-- The fingers are geared together: the right one mirrors the left one. -->
    <joint name="rg2_mirror" joint1="rg2_right_finger_joint" joint2="rg2_left_finger_joint"
           polycoef="0 1 0 0 0" solref="0.004 1"/>
  </equality>

  <actuator>
    <!-- Torque on the finger hinges (N m), positive opens. 3 N m covers 40 N at the pads. -->
    <motor name="rg2_left" joint="rg2_left_finger_joint" class="rg2"/>
    <motor name="rg2_right" joint="rg2_right_finger_joint" class="rg2"/>
  </actuator>
</mujoco>
