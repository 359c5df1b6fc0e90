# Held-out test scene (issue #23): obstacle_moving_stop's start posture, target, demonstration and
# randomization, with a 7 cm box 1 cm lower, sliding in from -y slower
# (0.25 m/s) and stopping 2 cm past the approach at 1.3 s, and the target drifting +y.
# Made for the test split's obstacle tables: no setting was chosen on it, and it is run
# on test seeds only (scenarios/obstacle_heldout_suite.yaml). Frames and the start
# geometry: scenarios/obstacle_moving_stop.yaml.
name: obstacle_heldout_moving_stop
description: >-
  A 7 cm box at z = 0.30 slides in from -y at 0.25 m/s and stops across the approach (y = +0.02) at 1.3 s; the target drifts +2 cm in y.
category: obstacle
method: dct
duration_s: 8.0  # s; every obstacle is at rest by 4 s
control_rate_hz: 100.0
seed: 0
robot:
  initial_q: [0.005, -0.052, 3.136, -2.209, 0.004, -0.412, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.66, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Translate {t_start: 0.0, t_end: 2.0, velocity: [0.0, 0.01, 0.0]}  # m/s
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/approach.csv
obstacles:
  - name: stopping_box
    size: [0.07, 0.07, 0.07]  # m
    pose: {translation: [0.48, -0.305, 0.30]}
    motion:
      - !Translate {t_start: 0.0, t_end: 1.3, velocity: [0.0, 0.25, 0.0]}  # m/s
    randomization:  # its own draws, uniform in +-value
      speed_scale: 0.15
      time_shift_s: 0.3  # s
      initial_offset_m: 0.02  # m
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
