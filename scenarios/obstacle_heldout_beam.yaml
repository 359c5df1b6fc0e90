# Held-out test scene (issue #23): obstacle_beam's start posture, target, demonstration and
# randomization, with the beam 1.5 cm lower (16.5-20.5 cm), its posts 2 cm
# nearer the middle, and the target drifting -y while it turns the other way.
# Made for the test split's obstacle tables: no setting was chosen on it, and it is run
# on test seeds only (scenarios/obstacle_heldout_suite.yaml). Frames and the start
# geometry: scenarios/obstacle_beam.yaml.
name: obstacle_heldout_beam
description: >-
  Beam at 16.5-20.5 cm across the approach; a -2 cm/s drift in y for 2 s and yaw -10 deg/s, 1-3 s.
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
    - !Translate {t_start: 0.0, t_end: 2.0, velocity: [0.0, -0.02, 0.0]}  # m/s
    - !Rotate {t_start: 1.0, t_end: 3.0, angular_velocity_deg: [0.0, 0.0, -10.0]}  # deg/s
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over_beam.csv
obstacles:
  - {name: beam, size: [0.04, 0.46, 0.04], pose: {translation: [0.53, 0.0, 0.185]}}
  - {name: post_left, size: [0.04, 0.04, 0.165], pose: {translation: [0.53, 0.25, 0.0825]}}
  - {name: post_right, size: [0.04, 0.04, 0.165], pose: {translation: [0.53, -0.25, 0.0825]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
