# Instantaneous yaw steps about the world z axis, tracked with the keypoint law by default.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: rotation_steps
description: >-
  Yaw steps of +25 deg at 1 s, -15 deg at 2.5 s and +20 deg at 4 s: final 30 deg.
category: rotation
method: dct-keypoint
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # Grasp frame at (0.45, 0, 0.40), camera on (0.65, 0, 0.03)
  # (scripts/start_pose.py): the target is in view from the first frame.
  initial_q: [-0.004, 0.102, 3.151, -1.538, -0.004, -1.185, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.65, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:  # superposed; times in s, world axes
    - !Step {t: 1.0, rotation_deg: [0.0, 0.0, 25.0]}  # deg, rotation vector
    - !Step {t: 2.5, rotation_deg: [0.0, 0.0, -15.0]}
    - !Step {t: 4.0, rotation_deg: [0.0, 0.0, 20.0]}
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
