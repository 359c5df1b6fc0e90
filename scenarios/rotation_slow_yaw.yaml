# A slow, steady yaw about the world z axis through the target origin.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: rotation_slow_yaw
description: >-
  Yaw at 8 deg/s for 4.8 s: 38 deg.
category: rotation
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # Grasp frame at (0.45, 0.08, 0.40), camera on (0.62, 0.05, 0.03)
  # (scripts/start_pose.py): the target is in view from the first frame.
  initial_q: [-0.164, 0.137, 3.052, -1.496, 0.128, -1.222, 1.514]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.62, 0.05, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:  # superposed; times in s, world axes
    - !Rotate {t_start: 0.0, t_end: 4.8, angular_velocity_deg: [0.0, 0.0, 8.0]}  # deg/s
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
