# The 20 scenarios of the paper's experiment (Table I), by category.
# Paths are relative to this file; each category repeats the scenario's own `category:`.
# The paper varies translation, rotation and mixed disturbances, obstacles, and illumination
# and background; the perception scenarios stand in for the last two with the simulated
# camera's faults (pixel noise, dropped frames, outlier keypoints, a slow, late camera).
name: paper_suite
scenarios:
  - {file: translation.yaml, category: translation}
  - {file: translation_slow_away.yaml, category: translation}
  - {file: translation_fast_sideways.yaml, category: translation}
  - {file: translation_zigzag.yaml, category: translation}
  - {file: translation_steps_toward.yaml, category: translation}
  - {file: rotation.yaml, category: rotation}
  - {file: rotation_slow_yaw.yaml, category: rotation}
  - {file: rotation_fast_reversal.yaml, category: rotation}
  - {file: rotation_steps.yaml, category: rotation}
  - {file: mixed_disturbance.yaml, category: mixed}
  - {file: mixed_drift_spin.yaml, category: mixed}
  - {file: mixed_steps_sine.yaml, category: mixed}
  - {file: obstacle_arc.yaml, category: obstacle}
  - {file: obstacle_low_wall.yaml, category: obstacle}
  - {file: obstacle_tall_wall.yaml, category: obstacle}
  - {file: obstacle_beam.yaml, category: obstacle}
  - {file: perception_pixel_noise.yaml, category: perception}
  - {file: perception_poor_illumination.yaml, category: perception}
  - {file: perception_cluttered_background.yaml, category: perception}
  - {file: perception_slow_camera.yaml, category: perception}
