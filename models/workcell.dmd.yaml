# Default dct-drake work cell: a table whose top surface is the world plane z = 0 and the
# Kinova Gen3 arm ("gen3") standing on it with base_link welded to the world origin.
# The arm starts at Kinova's "Home" configuration, deg [0, 15, 180, -130, 0, 55, 90].
#
# Obstacles and the moving target are not listed here: the scenario code adds them, so that one
# work cell serves every scenario.
directives:
- add_model:
    name: table
    file: package://dct_drake_models/table.sdf
- add_weld:
    parent: world
    child: table::table_top
    X_PC:
      # The table extends from x = -0.4 m to 1.0 m and y = -0.6 m to 0.6 m, under the
      # workspace in front of the robot (+x).
      translation: [0.3, 0.0, 0.0]
- add_model:
    name: gen3
    file: package://dct_drake_models/kinova_gen3/gen3_7dof.urdf
    default_joint_positions:
      joint_1: [0.0]
      joint_2: [0.2617993877991494]
      joint_3: [3.141592653589793]
      joint_4: [-2.2689280275926285]
      joint_5: [0.0]
      joint_6: [0.9599310885968813]
      joint_7: [1.5707963267948966]
- add_weld:
    parent: world
    child: gen3::base_link
