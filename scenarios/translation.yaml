# Translation-only disturbances within the first 5 s: a sideways push that reverses
# (a velocity jump at 1.5 s), an instantaneous step back in x, and a slow forward drift.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: translation
description: >-
  +y at 5 cm/s for 1.5 s, reversed for 1.5 s, a -4 cm step in x at 3.5 s, then +x at 3 cm/s for
  1 s; the target ends 1 cm short of its start in x.
category: translation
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
    - !Translate {t_start: 0.0, t_end: 1.5, velocity: [0.0, 0.05, 0.0]}   # m/s
    - !Translate {t_start: 1.5, t_end: 3.0, velocity: [0.0, -0.05, 0.0]}  # reversal
    - !Step {t: 3.5, translation: [-0.04, 0.0, 0.0]}                     # m
    - !Translate {t_start: 4.0, t_end: 5.0, velocity: [0.03, 0.0, 0.0]}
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
