# A tall wall close to the target: the demonstration climbs high over it and drops onto the
# grasp, while the target drifts along the wall (y) with a small sine.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
#
# Geometry: the grasp frame starts at (0.42, 0, 0.34), tilted 32 deg forward with the wrist
# camera on the target (scripts/start_pose.py); the grasp point is (0.72, y, 0.13). The wall
# spans x in [0.55, 0.58], y in [-0.20, 0.20], z in [0, 0.28]. The straight line from start
# to grasp passes it at z ~ 0.24, below its top; the demonstration (arc_over_tall_wall.csv:
# the same 0.30 m forward, 0.21 m down, rising 0.22 m above the chord late, so that the
# 9 cm wide gripper is past the wall before it drops) passes it at z ~ 0.42.
name: obstacle_tall_wall
description: >-
  Wall 28 cm high just before the target; +3 cm/s in y for 1.5 s and a 1.5 cm sine in y, 4 s.
category: obstacle
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  initial_q: [0.002, -0.076, 3.139, -2.013, 0.003, -0.639, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.72, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Translate {t_start: 0.0, t_end: 1.5, velocity: [0.0, 0.03, 0.0]}  # m/s
    - !Sine {t_start: 1.0, t_end: 4.0, amplitude: [0.0, 0.015, 0.0], frequency_hz: 0.5}  # m
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over_tall_wall.csv
obstacles:
  - {name: wall, size: [0.03, 0.40, 0.28], pose: {translation: [0.565, 0.0, 0.14]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
