# Zig-zag along the table diagonal: the velocity reverses every 1-1.5 s (not differentiable).
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: translation_zigzag
description: >-
  Diagonal (+x, +y) at 5 cm/s with four velocity reversals in 4.5 s; ends 2.5 cm back along the
  diagonal.
category: translation
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # Grasp frame at (0.42, -0.05, 0.40), camera on (0.62, -0.03, 0.03)
  # (scripts/start_pose.py): the target is in view from the first frame.
  initial_q: [0.082, 0.039, 3.225, -1.602, -0.070, -1.185, 1.592]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.62, -0.03, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:  # superposed; times in s, world axes
    - !Translate {t_start: 0.0, t_end: 1.0, velocity: [0.035, 0.035, 0.0]}  # m/s
    - !Translate {t_start: 1.0, t_end: 2.5, velocity: [-0.035, -0.035, 0.0]}  # reversal
    - !Translate {t_start: 2.5, t_end: 3.5, velocity: [0.035, 0.035, 0.0]}
    - !Translate {t_start: 3.5, t_end: 4.5, velocity: [-0.035, -0.035, 0.0]}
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
