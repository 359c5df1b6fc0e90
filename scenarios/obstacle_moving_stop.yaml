# A box slides into the approach and stops there (Translate, then rest).
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
#
# Geometry: the start of obstacle_beam (grasp frame at (0.40, 0, 0.28), tilted 33 deg forward
# with the wrist camera on the target); the grasp point is 10 cm above the box centre,
# (0.66, y, 0.13). Without obstacle the gripper (dct, demos/approach.csv) is near
# (0.45, 0, 0.30) at 0.5 s, (0.50, 0, 0.32) at 1 s, (0.55, 0, 0.28) at 1.5 s and at the grasp
# by about 2.5 s. The 8 cm box (x 0.44-0.52, z 0.27-0.35) slides in
# from y = +0.30 at 0.3 m/s (0-1 s) and stops at y = 0, on the straight approach, just
# before the gripper gets there: the gripper must pass beside, over or under it; it stays
# clear of the arm at the grasp (8 cm).
# The obstacle is randomized per attempt (its own draws) like the target; every method meets
# the same obstacle in the same attempt. The obstacle-aware baselines' planning models hold
# it at its pose as written (t = 0); dct's coupling and the safety layer see it move.
name: obstacle_moving_stop
description: >-
  An 8 cm box at z = 0.31 slides in from +y at 0.3 m/s and stops on the approach (y = 0) at 1 s; the target drifts -2 cm in y.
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
    - !Translate {t_start: 0.0, t_end: 2.0, velocity: [0.0, -0.01, 0.0]}  # m/s
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.2  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/approach.csv
obstacles:
  - name: stopping_box
    size: [0.08, 0.08, 0.08]  # m
    pose: {translation: [0.48, 0.30, 0.31]}
    motion:
      - !Translate {t_start: 0.0, t_end: 1.0, velocity: [0.0, -0.3, 0.0]}  # m/s
    randomization:  # its own draws, uniform in +-value
      speed_scale: 0.15
      time_shift_s: 0.3  # s
      initial_offset_m: 0.02  # m
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
