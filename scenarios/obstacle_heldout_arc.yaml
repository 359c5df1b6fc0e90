# Held-out test scene (issue #23): obstacle_arc's start posture, target, demonstration and
# randomization, with a lower wall (24 cm) 1 cm nearer the start, and the
# target drifting -y with a larger, faster sine.
# Made for the test split's obstacle tables: no setting was chosen on it, and it is run
# on test seeds only (scenarios/obstacle_heldout_suite.yaml). Frames and the start
# geometry: scenarios/obstacle_arc.yaml.
name: obstacle_heldout_arc
description: >-
  Wall 24 cm high between gripper and target; -4 cm drift in y and a 1.5 cm, 0.7 Hz sine in y, 4 s.
category: obstacle
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  initial_q: [0.007, -0.135, 3.136, -2.321, -0.001, -0.223, 1.569]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.68, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Translate {t_start: 0.0, t_end: 2.0, velocity: [0.0, -0.02, 0.0]}  # m/s
    - !Sine {t_start: 1.0, t_end: 4.0, amplitude: [0.0, 0.015, 0.0], frequency_hz: 0.7}  # m
  # Randomized like every other scenario, although the gripper's trailing finger clears
  # the wall's far edge by only 6-12 mm on the way down with no offset, so a goal up to 1 cm
  # nearer the wall may close that gap (an honest limit of the demonstrated arc).
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over.csv
obstacles:
  - {name: wall, size: [0.03, 0.40, 0.24], pose: {translation: [0.535, 0.0, 0.12]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
