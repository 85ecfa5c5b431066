<!--
  Universal Robots UR10 (CB3, not the UR10e) for MuJoCo 2.2.2. Standalone: loads on its own.

  Kinematics: the standard DH table, exactly. T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) with
    d1 = 0.1273, a2 = -0.612, a3 = -0.5723, d4 = 0.163941, d5 = 0.1157, d6 = 0.0922,
    alpha = (pi/2, 0, 0, pi/2, -pi/2, 0), all other a, d zero.
  Body ur10_base is DH frame 0 (the robot base B, z up). Body i (shoulder_link = 1, ...,
  wrist_3_link = 6) is DH frame i-1 rotated by q_i: joint i turns about the body's own z at its
  origin, and the next body sits at pos (a_i, 0, d_i) with quat Rx(alpha_i). Body flange (and
  site flange_site) is DH frame 6 = the UR tool0 frame, z out of the tool flange. At q = 0 the
  arm is stretched along -x of B, and the wrist sits d4 along -y of B.

  Units: m, kg, rad (compiler angle="radian": a scene that merges this file must use radians).

  Collision bits (contact iff (contype_a & conaffinity_b) || (contype_b & conaffinity_a)):
    robot  (arm links and gripper)          contype=1 conaffinity=2
    world  (table, rack, bin, objects)      contype=2 conaffinity=3
  so the robot touches the world, the world touches itself (objects on objects, objects on the
  bin), and robot parts never touch each other (arm self-collision is the planner's job, not
  the physics'). Bit 4 is free for later use. Visual geoms have contype=conaffinity=0.
  Geom groups: 2 = visual (shown by default), 3 = collision (hidden by default in mjvOption).

  Masses and centres of mass: Universal Robots, "DH Parameters for calculations of kinematics
  and dynamics" (support article, UR10 table): links 1-6 7.1, 12.7, 4.27, 2.0, 2.0, 0.365 kg with
  centres of mass, in DH frame i, (0.021, 0, 0.027), (0.38, 0, 0.158), (0.24, 0, 0.068),
  (0, 0.007, 0.018), (0, 0.007, 0.018), (0, 0, -0.026) m. Each body here is DH frame i-1 turned
  by q_i, so the inertial pos below is Tz(d_i) Tx(a_i) Rx(alpha_i) applied to UR's value, e.g.
  upper arm (-0.612 + 0.38, 0, 0.158). The base (welded, so it does not affect the dynamics)
  takes the rest of the published 28.9 kg: 28.9 - 28.435 = 0.465 kg.
  Inertias are an APPROXIMATION (UR publishes inertia tensors only for its larger arms): each
  link a solid cylinder of the published mass, radius the joint housing, length the link
  (I_axis = m r^2 / 2, I_perp = m (3 r^2 + L^2) / 12; e.g. upper arm r 0.075, L 0.612).

  Limits: position +-2 pi on every joint. Torque 330, 330, 150, 56, 56, 56 N m: the actuator
  forcerange, and sim/sim_state.cc clamps the servo's whole torque (P, D and feed-forward
  together) to it. Speed 2.0944, 2.0944, pi, pi, pi, pi rad/s: NOT enforced here, the
  trajectory layer keeps to them.

  Servo: position actuators (a pure P servo, kp below) with the D term as passive joint
  damping, which the Euler and implicit integrators both treat implicitly (stable at large
  damping). The controller is expected to write the feed-forward
      qfrc_applied = qfrc_bias + dof_damping * qd_ref (+ M qdd_ref)
  so that kp only corrects errors; without the damping term a moving joint lags by
  damping * qd / kp (e.g. 600 * 2 / 20000 = 0.06 rad on the shoulder at full speed). Note that
  forcerange limits the actuator (kp) part only: the controller keeps its feed-forward plus the
  actuator force plus the damping within the torque limits itself (sim/sim_state.cc).
  Gains: shoulder joints kp 20000 N m/rad with damping 600 N m s/rad, elbow 10000 with 250,
  wrists 2000 with 20; damping ratios about 0.4-1.5 over the arm's inertia range (armature
  included), and at 2 ms kp/inertia stays far inside Euler's stability bound. Measured in
  tests/sim/rg2_grasp_test.cc: 0.08 mrad peak tracking error at 0.9 rad/s with the
  feed-forward, 0.4 mm flange sag under a 0.5 kg payload the feed-forward does not know about.
  Armature stands in for the reflected rotor inertia of the harmonic drives (unverified).
-->
<mujoco model="ur10">
  <compiler angle="radian"/>

  <default>
    <default class="ur10">
      <joint type="hinge" axis="0 0 1" limited="true" range="-6.283185307179586 6.283185307179586"/>
      <position ctrllimited="true" ctrlrange="-6.283185307179586 6.283185307179586"
                forcelimited="true"/>
      <default class="ur10_size4">
        <joint armature="0.5" damping="600"/>
        <position kp="20000" forcerange="-330 330"/>
      </default>
      <default class="ur10_size3">
        <joint armature="0.3" damping="250"/>
        <position kp="10000" forcerange="-150 150"/>
      </default>
      <default class="ur10_size2">
        <joint armature="0.1" damping="20"/>
        <position kp="2000" forcerange="-56 56"/>
      </default>
      <default class="ur10_visual">
        <geom type="cylinder" group="2" contype="0" conaffinity="0" material="ur10_silver"/>
      </default>
      <default class="ur10_collision">
        <geom type="cylinder" group="3" contype="1" conaffinity="2" condim="3"
              rgba="0.9 0.3 0.3 0.4"/>
      </default>
      <site group="4" rgba="1 0.5 0 1" size="0.005"/>
    </default>
  </default>

  <asset>
    <material name="ur10_silver" rgba="0.80 0.82 0.84 1" specular="0.6" shininess="0.6"/>
    <material name="ur10_grey" rgba="0.30 0.31 0.33 1" specular="0.3" shininess="0.3"/>
    <material name="ur10_dark_blue" rgba="0.10 0.20 0.45 1" specular="0.4" shininess="0.5"/>
    <material name="ur10_light_blue" rgba="0.45 0.68 0.86 1" specular="0.4" shininess="0.5"/>
  </asset>

  <worldbody>
    <!-- DH frame 0 = robot base B. Welded to the world (no joint). -->
    <body name="ur10_base" childclass="ur10">
      <inertial pos="0 0 0.03" mass="0.465" diaginertia="0.001081 0.001081 0.001883"/>
      <geom class="ur10_visual" name="ur10_base_plate" fromto="0 0 0 0 0 0.012" size="0.095"
            material="ur10_grey"/>
      <geom class="ur10_visual" name="ur10_base_housing" fromto="0 0 0.012 0 0 0.056" size="0.075"/>
      <geom class="ur10_visual" name="ur10_base_ring" fromto="0 0 0.056 0 0 0.064" size="0.077"
            material="ur10_dark_blue"/>
      <geom class="ur10_collision" name="ur10_base_col" fromto="0 0 0 0 0 0.064" size="0.095"/>

      <!-- Joint 1 about z of B. The shoulder carries joint 2 at height d1 along -y. -->
      <body name="shoulder_link">
        <joint name="shoulder_pan_joint" class="ur10_size4"/>
        <inertial pos="0.021 -0.027 0.1273" mass="7.1" diaginertia="0.028730 0.028730 0.019969"/>
        <geom class="ur10_visual" name="shoulder_column" fromto="0 0 0.064 0 0 0.1273" size="0.075"/>
        <geom class="ur10_visual" name="shoulder_j2_housing" fromto="0 0.075 0.1273 0 -0.16 0.1273"
              size="0.075"/>
        <geom class="ur10_visual" name="shoulder_j2_cap" fromto="0 0.075 0.1273 0 0.085 0.1273"
              size="0.068" material="ur10_light_blue"/>
        <geom class="ur10_visual" name="shoulder_j2_ring" fromto="0 -0.16 0.1273 0 -0.168 0.1273"
              size="0.077" material="ur10_dark_blue"/>
        <geom class="ur10_collision" name="shoulder_col_column" fromto="0 0 0.064 0 0 0.13" size="0.075"/>
        <geom class="ur10_collision" name="shoulder_col_j2" fromto="0 0.085 0.1273 0 -0.168 0.1273"
              size="0.075"/>

        <!-- DH frame 1 (Tz(d1) Rx(pi/2)): z = joint 2 axis (-y of B at q1 = 0). The upper-arm
             tube runs along -x at 0.220941 along z (the UR10 shoulder offset), where the joint 2
             output end-piece is. -->
        <body name="upper_arm_link" pos="0 0 0.1273" quat="0.7071067811865476 0.7071067811865476 0 0">
          <joint name="shoulder_lift_joint" class="ur10_size4"/>
          <inertial pos="-0.232 0 0.158" mass="12.7" diaginertia="0.035719 0.414247 0.414247"/>
          <geom class="ur10_visual" name="upper_arm_j2_endpiece" fromto="0 0 0.168 0 0 0.28" size="0.075"/>
          <geom class="ur10_visual" name="upper_arm_j2_cap" fromto="0 0 0.28 0 0 0.29" size="0.068"
                material="ur10_light_blue"/>
          <geom class="ur10_visual" name="upper_arm_tube" fromto="-0.05 0 0.220941 -0.57 0 0.220941"
                size="0.054"/>
          <geom class="ur10_visual" name="upper_arm_j3_housing" fromto="-0.612 0 0.11 -0.612 0 0.28"
                size="0.062"/>
          <geom class="ur10_visual" name="upper_arm_j3_cap" fromto="-0.612 0 0.28 -0.612 0 0.29"
                size="0.056" material="ur10_light_blue"/>
          <geom class="ur10_visual" name="upper_arm_j3_ring" fromto="-0.612 0 0.104 -0.612 0 0.11"
                size="0.064" material="ur10_dark_blue"/>
          <geom class="ur10_collision" name="upper_arm_col_tube" type="capsule"
                fromto="-0.04 0 0.220941 -0.57 0 0.220941" size="0.058"/>
          <geom class="ur10_collision" name="upper_arm_col_j2" fromto="0 0 0.165 0 0 0.29" size="0.075"/>
          <geom class="ur10_collision" name="upper_arm_col_j3" fromto="-0.612 0 0.104 -0.612 0 0.29"
                size="0.062"/>

          <!-- DH frame 2 (Tx(a2)): elbow. The forearm tube is at 0.220941 - 0.1719 = 0.049041
               along z (the UR10 elbow offset). -->
          <body name="forearm_link" pos="-0.612 0 0">
            <joint name="elbow_joint" class="ur10_size3"/>
            <inertial pos="-0.3323 0 0.068" mass="4.27" diaginertia="0.012009 0.122550 0.122550"/>
            <geom class="ur10_visual" name="forearm_j3_endpiece" fromto="0 0 -0.005 0 0 0.104" size="0.062"/>
            <geom class="ur10_visual" name="forearm_j3_cap" fromto="0 0 -0.015 0 0 -0.005" size="0.056"
                  material="ur10_light_blue"/>
            <geom class="ur10_visual" name="forearm_tube" fromto="-0.04 0 0.049041 -0.54 0 0.049041"
                  size="0.043"/>
            <geom class="ur10_visual" name="forearm_j4_housing" fromto="-0.5723 0 -0.005 -0.5723 0 0.095"
                  size="0.047"/>
            <geom class="ur10_visual" name="forearm_j4_cap" fromto="-0.5723 0 -0.013 -0.5723 0 -0.005"
                  size="0.042" material="ur10_light_blue"/>
            <geom class="ur10_collision" name="forearm_col_tube" type="capsule"
                  fromto="-0.05 0 0.049041 -0.53 0 0.049041" size="0.047"/>
            <geom class="ur10_collision" name="forearm_col_j3" fromto="0 0 -0.015 0 0 0.104" size="0.062"/>
            <geom class="ur10_collision" name="forearm_col_j4" fromto="-0.5723 0 -0.013 -0.5723 0 0.095"
                  size="0.047"/>

            <!-- DH frame 3 (Tx(a3)): wrist 1, axis parallel to joints 2 and 3. Joint 5 crosses
                 its axis at d4 = 0.163941 = 0.220941 - 0.1719 + 0.1149. -->
            <body name="wrist_1_link" pos="-0.5723 0 0">
              <joint name="wrist_1_joint" class="ur10_size2"/>
              <inertial pos="0 -0.018 0.170941" mass="2.0" diaginertia="0.003650 0.003650 0.002500"/>
              <geom class="ur10_visual" name="wrist_1_ring" fromto="0 0 0.095 0 0 0.101" size="0.049"
                    material="ur10_dark_blue"/>
              <geom class="ur10_visual" name="wrist_1_rotor" fromto="0 0 0.101 0 0 0.125" size="0.047"/>
              <geom class="ur10_visual" name="wrist_1_j5_housing" fromto="0 0.047 0.163941 0 -0.055 0.163941"
                    size="0.047"/>
              <geom class="ur10_visual" name="wrist_1_j5_cap" fromto="0 0.047 0.163941 0 0.055 0.163941"
                    size="0.042" material="ur10_light_blue"/>
              <geom class="ur10_collision" name="wrist_1_col_rotor" fromto="0 0 0.095 0 0 0.13" size="0.047"/>
              <geom class="ur10_collision" name="wrist_1_col_j5" fromto="0 0.055 0.163941 0 -0.055 0.163941"
                    size="0.047"/>

              <!-- DH frame 4 (Tz(d4) Rx(pi/2)): wrist 2, z = -y of wrist 1. -->
              <body name="wrist_2_link" pos="0 0 0.163941" quat="0.7071067811865476 0.7071067811865476 0 0">
                <joint name="wrist_2_joint" class="ur10_size2"/>
                <inertial pos="0 0.018 0.1087" mass="2.0" diaginertia="0.003650 0.002500 0.003650"/>
                <geom class="ur10_visual" name="wrist_2_ring" fromto="0 0 0.055 0 0 0.061" size="0.049"
                      material="ur10_dark_blue"/>
                <geom class="ur10_visual" name="wrist_2_rotor" fromto="0 0 0.061 0 0 0.08" size="0.047"/>
                <geom class="ur10_visual" name="wrist_2_j6_housing" fromto="0 -0.047 0.1157 0 0.055 0.1157"
                      size="0.047"/>
                <geom class="ur10_visual" name="wrist_2_j6_cap" fromto="0 -0.055 0.1157 0 -0.047 0.1157"
                      size="0.042" material="ur10_light_blue"/>
                <geom class="ur10_collision" name="wrist_2_col_rotor" fromto="0 0 0.055 0 0 0.08" size="0.047"/>
                <geom class="ur10_collision" name="wrist_2_col_j6" fromto="0 -0.055 0.1157 0 0.055 0.1157"
                      size="0.047"/>

                <!-- DH frame 5 (Tz(d5) Rx(-pi/2)): wrist 3, axis parallel to wrist 1. -->
                <body name="wrist_3_link" pos="0 0 0.1157" quat="0.7071067811865476 -0.7071067811865476 0 0">
                  <joint name="wrist_3_joint" class="ur10_size2"/>
                  <inertial pos="0 0 0.0662" mass="0.365" diaginertia="0.000233 0.000233 0.000370"/>
                  <geom class="ur10_visual" name="wrist_3_ring" fromto="0 0 0.055 0 0 0.061" size="0.049"
                        material="ur10_dark_blue"/>
                  <geom class="ur10_visual" name="wrist_3_rotor" fromto="0 0 0.061 0 0 0.08" size="0.045"/>
                  <geom class="ur10_visual" name="wrist_3_tool_flange" fromto="0 0 0.08 0 0 0.0922"
                        size="0.0315" material="ur10_grey"/>
                  <geom class="ur10_collision" name="wrist_3_col" fromto="0 0 0.055 0 0 0.0922" size="0.047"/>

                  <!-- DH frame 6 (Tz(d6)) = UR tool0: the tool flange face, z out of it. The
                       gripper's top body goes in here. -->
                  <body name="flange" pos="0 0 0.0922">
                    <site name="flange_site"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="shoulder_pan" joint="shoulder_pan_joint" class="ur10_size4"/>
    <position name="shoulder_lift" joint="shoulder_lift_joint" class="ur10_size4"/>
    <position name="elbow" joint="elbow_joint" class="ur10_size3"/>
    <position name="wrist_1" joint="wrist_1_joint" class="ur10_size2"/>
    <position name="wrist_2" joint="wrist_2_joint" class="ur10_size2"/>
    <position name="wrist_3" joint="wrist_3_joint" class="ur10_size2"/>
  </actuator>
</mujoco>
