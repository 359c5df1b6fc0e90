# A horizontal beam on two posts across the approach: the demonstration passes over the
# beam, while the target slides along it (y) and turns.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
#
# Geometry: the grasp frame starts at (0.40, 0, 0.28), tilted 33 deg forward with the wrist
# camera on the target (scripts/start_pose.py); the grasp point is (0.66, y, 0.13). The beam
# spans x in [0.51, 0.55], y in [-0.25, 0.25], z in [0.18, 0.22], on posts at y = +-0.27.
# The straight line from start to grasp passes through it (z ~ 0.21 at x = 0.52); the
# demonstration (arc_over_beam.csv: the same 0.26 m forward, 0.15 m down, rising 0.15 m
# above the chord a little after mid-way) passes it at z ~ 0.35. The gap under the beam is
# open but lower than the gripper's start.
name: obstacle_beam
description: >-
  Beam at 18-22 cm across the approach; a +2 cm/s drift in y for 2 s and yaw 10 deg/s, 1-3 s.
category: obstacle
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  initial_q: [0.005, -0.052, 3.136, -2.209, 0.004, -0.412, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.66, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Translate {t_start: 0.0, t_end: 2.0, velocity: [0.0, 0.02, 0.0]}  # m/s
    - !Rotate {t_start: 1.0, t_end: 3.0, angular_velocity_deg: [0.0, 0.0, 10.0]}  # deg/s
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over_beam.csv
obstacles:
  - {name: beam, size: [0.04, 0.50, 0.04], pose: {translation: [0.53, 0.0, 0.20]}}
  - {name: post_left, size: [0.04, 0.04, 0.18], pose: {translation: [0.53, 0.27, 0.09]}}
  - {name: post_right, size: [0.04, 0.04, 0.18], pose: {translation: [0.53, -0.27, 0.09]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
