# Smooth and non-smooth disturbances mixed, tracked with the keypoint law by default.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: mixed_steps_sine
description: >-
  A 2.5 cm sine in y, yaw -10 deg/s for 1.5 s, a -20 deg yaw step at 2 s, a -3 cm step in x at
  3.5 s, then +x at 2 cm/s.
category: mixed
method: dct-keypoint
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # Grasp frame at (0.46, -0.04, 0.40), camera on (0.66, 0, 0.03)
  # (scripts/start_pose.py): the target is in view from the first frame.
  initial_q: [0.091, 0.117, 3.210, -1.526, -0.118, -1.164, 1.602]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.66, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:  # superposed; times in s, world axes
    - !Sine {t_start: 0.0, t_end: 4.0, amplitude: [0.0, 0.025, 0.0], frequency_hz: 0.5}  # m
    - !Rotate {t_start: 0.0, t_end: 1.5, angular_velocity_deg: [0.0, 0.0, -10.0]}  # deg/s
    - !Step {t: 2.0, rotation_deg: [0.0, 0.0, -20.0]}  # deg
    - !Step {t: 3.5, translation: [-0.03, 0.0, 0.0]}  # m
    - !Translate {t_start: 4.0, t_end: 4.8, velocity: [0.02, 0.0, 0.0]}  # m/s
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/approach.csv
obstacles: []
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
