# Illumination, coloured light, rendered: a warm (orange) key light raking in low from the
# side and a dim fill, so the box's faces are unevenly and tinted lit; the
# illumination_low_light motion.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: rendered_coloured_light
description: >-
  Orange key light from the side at 25 deg elevation, fill 0.15 (rendered); the
  illumination_low_light motion.
category: illumination
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # Grasp frame at (0.45, 0, 0.40), camera on (0.60, -0.04, 0.03)
  # (scripts/start_pose.py): the target is in view from the first frame.
  initial_q: [-0.031, 0.121, 3.142, -1.509, 0.057, -1.225, 1.546]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.60, -0.04, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:  # superposed; times in s, world axes
    - !Translate {t_start: 0.0, t_end: 2.0, velocity: [0.0, 0.04, 0.0]}  # m/s
    - !Rotate {t_start: 1.0, t_end: 3.0, angular_velocity_deg: [0.0, 0.0, 10.0]}  # deg/s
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
perception:
  mode: rendered
  rendered:
    light_color: [1.0, 0.55, 0.2]  # r, g, b
    light_direction: [-0.3, -0.85, -0.45]  # travels toward -y, 25 deg down
    light_intensity: 0.9
    fill_intensity: 0.15
