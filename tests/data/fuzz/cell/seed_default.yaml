# The default cell: a UR10 (CB3) on a 0.8 m pedestal, an OnRobot RG2, a Kinect v1 class camera
# beside the gripper on the wrist, and a three-row shelf rack whose middle bin is picked from.
# Every key and its unit: scenarios/README.md ("Cell files"). Scenarios name a cell with
# `cell:` and may override any key below in their own rack/robot/camera/gripper/pick/safety.
name: default
description: UR10 + RG2 + wrist Kinect v1 in front of a 3-row rack, picking from the middle bin

rack:
  pose: {xyz: [0.80, 0.0, 0.0], rpy: [0, 0, 0]}   # rack frame in the world: front face centre on the floor
  bin_width: 0.40       # m, interior along y
  bin_height: 0.40      # m, floor to the shelf above
  bin_depth: 0.40       # m, interior along x (into the rack)
  wall: 0.018           # m, board thickness
  lip: 0.03             # m, front lip on each shelf
  bottom: 0.45          # m, top of the lowest shelf above the floor
  rows: 3
  columns: 1
  target_row: 1
  target_column: 0
  color: [0.72, 0.66, 0.55]
  friction: 0.6

robot:
  base: {xyz: [0.0, 0.0, 0.80], rpy: [0, 0, 0]}   # base frame B in the world
  pedestal: true
  # observe_q: [...]    # optional joint configuration of the observe pose; default: IK for camera.observe
  dh:                   # UR10 CB3 nominal values; put a calibrated arm's table here
    d: [0.1273, 0.0, 0.0, 0.163941, 0.1157, 0.0922]
    a: [0.0, -0.612, -0.5723, 0.0, 0.0, 0.0]
    alpha: [1.5707963267948966, 0.0, 0.0, 1.5707963267948966, -1.5707963267948966, 0.0]

camera:
  width: 640
  height: 480
  fy: 525.0
  noise: kinect_v1
  mount: {xyz: [0.0, -0.11, 0.04], rpy: [0, 0, 0]}   # optical frame in the flange frame (hand-eye)
  observe: {look_at: [0.0, 0.0, 0.04], distance: 0.65, elevation: 0.55, azimuth: 0.0}

gripper:
  max_opening: 0.110    # m
  min_force: 3.0        # N per pad
  max_force: 40.0

pick:
  pregrasp_offset: 0.06
  grip_force: 20.0
  lift_height: 0.08
  min_lift: 0.02
  retreat_distance: 0.35
  hold_time: 1.0
  joint_speed_scale: 1.0

safety:
  speed_fraction: 0.1        # of the UR10's joint speeds, on the real arm
  max_speed_fraction: 0.5
  workspace_min: [-1.5, -1.5, -0.9]   # m, flange box in the base frame
  workspace_max: [1.5, 1.5, 1.5]
