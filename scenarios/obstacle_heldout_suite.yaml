# Held-out obstacle scenes for the test split (issue #23): each is one of the obstacle suites'
# scenes (obstacle_suite.yaml, obstacle_moving_suite.yaml) with other obstacle heights,
# offsets and speeds and another target motion, keeping the dev scene's start posture and
# demonstration. Nothing was tuned on them; run them with --split test only.
name: obstacle_heldout_suite
scenarios:
  - {file: obstacle_heldout_arc.yaml, category: obstacle}
  - {file: obstacle_heldout_low_wall.yaml, category: obstacle}
  - {file: obstacle_heldout_tall_wall.yaml, category: obstacle}
  - {file: obstacle_heldout_beam.yaml, category: obstacle}
  - {file: obstacle_heldout_moving_swing.yaml, category: obstacle}
  - {file: obstacle_heldout_moving_slide.yaml, category: obstacle}
  - {file: obstacle_heldout_moving_stop.yaml, category: obstacle}
  - {file: obstacle_heldout_moving_leave.yaml, category: obstacle}
