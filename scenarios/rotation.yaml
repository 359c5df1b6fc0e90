# Rotation-only disturbances about the world z axis through the target origin, in the first
# 5 s: 40 deg of yaw, 15 deg back, then a 10 deg step (peak 40 deg, final 35 deg).
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: rotation
description: >-
  Yaw at 20 deg/s for 2 s, -10 deg/s for 1.5 s, then a +10 deg step at 4.5 s.
category: rotation
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # The grasp frame starts at (0.45, 0, 0.40), tilted 18 deg from straight down, with the
  # wrist camera looking at (0.60, 0, 0.03): the target is in view from the first frame.
  initial_q: [-0.004, 0.102, 3.151, -1.538, -0.004, -1.185, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.60, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Rotate {t_start: 0.0, t_end: 2.0, angular_velocity_deg: [0.0, 0.0, 20.0]}   # deg/s
    - !Rotate {t_start: 2.5, t_end: 4.0, angular_velocity_deg: [0.0, 0.0, -10.0]}
    - !Step {t: 4.5, rotation_deg: [0.0, 0.0, 10.0]}  # deg, rotation vector
  # No time shift: the disturbance ends where the description says.
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.0  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/approach.csv
obstacles: []
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
