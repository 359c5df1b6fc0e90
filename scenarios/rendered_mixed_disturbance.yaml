# mixed_disturbance seen by the rendered camera: Drake's RgbdSensor renders the work cell,
# the ArUco markers on the box are detected and PnP is solved on them (dct_drake/rendering.py,
# dct_drake/marker_detection.py); default lights, no clutter.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
name: rendered_mixed_disturbance
description: >-
  Sideways drift, a 36 deg yaw, a 2 cm sine in x and a -3 cm step in y, all within 5 s;
  rendered camera, default lights.
category: mixed
method: dct
duration_s: 12.0
control_rate_hz: 100.0
seed: 0
robot:
  # The grasp frame starts at (0.45, 0, 0.40), tilted 18 deg from straight down, with the
  # wrist camera looking at (0.60, 0, 0.03): the target is in view from the first frame.
  initial_q: [-0.004, 0.102, 3.151, -1.538, -0.004, -1.185, 1.564]  # rad
  max_joint_speed: 1.0472  # rad/s, every joint (pi/3, as in the paper)
target:
  initial_pose: {translation: [0.60, 0.05, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:  # superposed; times in s, world axes
    - !Translate {t_start: 0.0, t_end: 2.5, velocity: [0.0, 0.04, 0.0]}  # m/s
    - !Rotate {t_start: 1.0, t_end: 4.0, angular_velocity_deg: [0.0, 0.0, 12.0]}  # deg/s
    - !Sine {t_start: 0.0, t_end: 5.0, amplitude: [0.02, 0.0, 0.0], frequency_hz: 0.5}  # m
    - !Step {t: 3.0, translation: [0.0, -0.03, 0.0]}  # m
# Grasp frame in the target frame: 10 cm above the box centre, gripper z pointing down.
  # No time shift: the disturbance ends where the description says.
  randomization:  # drawn per attempt from the trial seed, uniform in +-value
    speed_scale: 0.15  # relative, every segment's speed, amplitude and step
    time_shift_s: 0.0  # s
    initial_offset_m: 0.01  # m, start position in x and y
    initial_yaw_deg: 5.0  # deg
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/approach.csv  # relative to this file
obstacles: []
success:
  position_tolerance_m: 0.010  # the paper's +-10 mm grasp tolerance
  orientation_tolerance: 0.05  # APE
perception:
  mode: rendered  # default rendered settings (perception.rendered)
