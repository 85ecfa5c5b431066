# The loopback twin of the default cell: models/cells/default.yaml (the same rack, robot, camera,
# gripper and pick; a test keeps them equal) plus a real: section naming the servers of
# `pickbench twin` on 127.0.0.1, so that
#   pickbench twin scenarios/X.yaml &
#   pickbench pick scenarios/X.yaml --backend real --cell models/cells/twin.yaml --execute --out DIR
# picks through the whole network path. The real: keys: drivers/README.md ("Cell files").
name: twin
description: the default cell's loopback twin (pickbench twin on 127.0.0.1)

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
  # The twin is a simulation: full speed, as --backend sim runs the same scenario, so that the
  # two agree trial by trial. A real cell keeps 0.1 (the default) until its motions are trusted.
  speed_fraction: 1.0
  max_speed_fraction: 1.0
  workspace_min: [-1.5, -1.5, -0.9]   # m, flange box in the base frame
  workspace_max: [1.5, 1.5, 1.5]

real:
  # stale_periods 24 (200 ms): the twin and its client share a loaded desktop or CI machine,
  # which stalls a process for tens of milliseconds now and then; a real cell keeps 3.
  controller: {host: 127.0.0.1, rtde_port: 30004, script_port: 30002, dashboard_port: 29999, stale_periods: 24}
  gripper: {host: 127.0.0.1, port: 5502, unit: 65}   # a real Compute Box answers on 502
  # The twin's frame stream: the first frame rendered after the capture call (0.4 s settle:
  # the renderer's 4 Hz). `source: kinect, settle: 1.0` reads the twin's live fakenect
  # recording through libfreenect instead (pickbench twin --camera kinect; it drifts behind
  # under load, drivers/README.md).
  camera: {source: frames, settle: 0.4}
  twin: {host: 127.0.0.1, port: 30500}   # the twin's own control port (not a UR or OnRobot protocol)
