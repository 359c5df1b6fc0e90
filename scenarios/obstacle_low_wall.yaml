# A low wall close to the gripper start: the demonstration arcs over it while the target
# drifts along the wall (y) and turns a little.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
#
# Geometry: the grasp frame starts low at (0.42, 0, 0.25), tilted 38 deg forward with the
# wrist camera on the target (scripts/start_pose.py); the grasp point is (0.70, y, 0.13).
# The wall spans x in [0.50, 0.53], y in [-0.20, 0.20], z in [0, 0.23]. The straight line
# from start to grasp passes it at z ~ 0.21, below its top; the demonstration
# (arc_over_low_wall.csv: the same 0.28 m forward, 0.12 m down, 0.18 m above the chord
# mid-way) passes it at z ~ 0.37 and is past its far edge, with the 9 cm wide gripper,
# before it drops.
name: obstacle_low_wall
description: >-
  Wall 23 cm high 8 cm in front of the start; -3 cm/s in y for 1.5 s and a 10 deg yaw, 3 s.
category: obstacle
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  initial_q: [0.006, 0.031, 3.137, -2.320, 0.001, -0.121, 1.565]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.70, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Translate {t_start: 0.5, t_end: 2.0, velocity: [0.0, -0.03, 0.0]}  # m/s
    - !Rotate {t_start: 1.0, t_end: 3.0, angular_velocity_deg: [0.0, 0.0, 5.0]}  # deg/s
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over_low_wall.csv
obstacles:
  - {name: wall, size: [0.03, 0.40, 0.23], pose: {translation: [0.515, 0.0, 0.115]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
