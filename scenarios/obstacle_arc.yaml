# A wall between the gripper start and the target: the demonstration arcs over it, and the
# target moves only mildly, along the wall (y), so the arc stays valid.
# Frames (see dct_drake/scenario.py): world = robot base, +z up, table top at z = 0; the
# target origin is the centre of the 6 cm box, so it rests on the table at z = 0.03.
#
# Geometry: the gripper (end_effector_link) starts near (0.456, 0.002, 0.434); the grasp
# point is 10 cm above the box centre, (0.63, y, 0.13). The wall spans x in [0.52, 0.55],
# y in [-0.15, 0.15], z in [0, 0.30]; the straight line from start to grasp crosses it
# (it is below the wall top for x > 0.53), so a direct approach collides.
name: obstacle_arc
description: >-
  Wall 30 cm high between gripper and target; +4 cm drift in y and a 1 cm sine in y, 4 s.
duration_s: 15.0
control_rate_hz: 100.0
seed: 0
robot:
  initial_q: [0.0, 0.26, 3.14, -2.27, 0.0, 0.96, 1.57]  # rad
  max_joint_speed: 1.0472  # rad/s
target:
  initial_pose: {translation: [0.63, 0.0, 0.03], rotation: !Rpy {deg: [0, 0, 0]}}
  size: [0.06, 0.06, 0.06]  # m
  motion:
    - !Translate {t_start: 0.0, t_end: 2.0, velocity: [0.0, 0.02, 0.0]}  # m/s
    - !Sine {t_start: 1.0, t_end: 4.0, amplitude: [0.0, 0.01, 0.0], frequency_hz: 0.5}  # m
grasp_offset: {translation: [0.0, 0.0, 0.10], rotation: !Rpy {deg: [180, 0, 0]}}
demonstration: demos/arc_over.csv
obstacles:
  - {name: wall, size: [0.03, 0.30, 0.30], pose: {translation: [0.535, 0.0, 0.15]}}
success:
  position_tolerance_m: 0.010
  orientation_tolerance: 0.05
