# Held-out test scene (issue #23): obstacle_low_wall's start posture, target, demonstration and
# randomization, with a lower wall (21 cm) 5 mm nearer the start, and the
# target drifting the other way (+y) and turning the other way.
# Made for the test split's obstacle tables: no setting was chosen on it, and it is run
# on test seeds only (scenarios/obstacle_heldout_suite.yaml). Frames and the start
# geometry: scenarios/obstacle_low_wall.yaml.
name: obstacle_heldout_low_wall
description: >-
  Wall 21 cm high 7.5 cm in front of the start; +3 cm/s in y for 1.5 s and a -10 deg yaw, 3 s.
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
    - !Translate {t_start: 0.5, t_end: 2.0, velocity: [0.0, 0.03, 0.0]}  # m/s
    - !Rotate {t_start: 1.0, t_end: 3.0, angular_velocity_deg: [0.0, 0.0, -5.0]}  # deg/s
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over_low_wall.csv
obstacles:
  - {name: wall, size: [0.03, 0.40, 0.21], pose: {translation: [0.51, 0.0, 0.105]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
