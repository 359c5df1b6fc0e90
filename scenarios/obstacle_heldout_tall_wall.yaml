# Held-out test scene (issue #23): obstacle_tall_wall's start posture, target, demonstration and
# randomization, with a wall 1 cm lower (27 cm) and 5 mm nearer the start,
# and the target drifting -y with a faster sine.
# Made for the test split's obstacle tables: no setting was chosen on it, and it is run
# on test seeds only (scenarios/obstacle_heldout_suite.yaml). Frames and the start
# geometry: scenarios/obstacle_tall_wall.yaml.
name: obstacle_heldout_tall_wall
description: >-
  Wall 27 cm high just before the target; -2.5 cm/s in y for 1.5 s and a 1 cm, 0.7 Hz sine in y, 4 s.
category: obstacle
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  initial_q: [0.002, -0.076, 3.139, -2.013, 0.003, -0.639, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.72, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Translate {t_start: 0.0, t_end: 1.5, velocity: [0.0, -0.025, 0.0]}  # m/s
    - !Sine {t_start: 1.0, t_end: 4.0, amplitude: [0.0, 0.01, 0.0], frequency_hz: 0.7}  # m
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over_tall_wall.csv
obstacles:
  - {name: wall, size: [0.03, 0.40, 0.27], pose: {translation: [0.56, 0.0, 0.135]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
