# Illumination, over-exposed, rendered: a bright key light and an exposure gain of 2.5, so
# the white margins and the lit faces clip at 255 and the markers' edges bloom; the
# illumination_long_exposure motion.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: rendered_overexposed
description: >-
  Key light 1.5 and exposure gain 2.5 (rendered, clipped at 8 bits); the
  illumination_long_exposure motion.
category: illumination
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # Grasp frame at (0.45, -0.02, 0.40), camera on (0.66, -0.02, 0.03)
  # (scripts/start_pose.py): the target is in view from the first frame.
  initial_q: [0.014, 0.101, 3.169, -1.536, 0.007, -1.184, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.66, -0.02, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:  # superposed; times in s, world axes
    - !Translate {t_start: 0.0, t_end: 1.5, velocity: [-0.05, 0.0, 0.0]}  # m/s
    - !Translate {t_start: 1.5, t_end: 3.0, velocity: [0.05, 0.0, 0.0]}  # reversal
    - !Translate {t_start: 3.0, t_end: 4.5, velocity: [0.0, 0.03, 0.0]}
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/approach.csv
obstacles: []
dct:
  # With the slow, late camera the target reverses twice during a demonstration-paced
  # approach; at 0.7 times the demonstration it settled in 2.5 / 3.2 s against 3.1 / 3.3 s at
  # eta 1 (seeds 0 / 1), with the same error.
  eta: 0.7
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
perception:
  mode: rendered
  rendered:
    light_intensity: 1.5
    exposure_gain: 2.5
