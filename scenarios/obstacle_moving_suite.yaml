# Moving obstacles crossing the approach (issue #15): a rod swinging through, a box sliding
# across, one that stops in the way, one that leaves. Each randomized per attempt (target and
# obstacle, from the trial seed) like the other suites. dct reacts through its obstacle
# coupling term (dct_drake.obstacle_coupling; dct-no-coupling is the ablation); every method
# that ends in the shared differential IK gets the safety layer's slowdown near a moving
# obstacle; the obstacle-aware baselines plan on the obstacles' poses as written (t = 0).
# Kept beside obstacle_suite.yaml (tests/test_suite.py pins that suite at four scenes).
name: obstacle_moving_suite
scenarios:
  - {file: obstacle_moving_swing.yaml, category: obstacle}
  - {file: obstacle_moving_slide.yaml, category: obstacle}
  - {file: obstacle_moving_stop.yaml, category: obstacle}
  - {file: obstacle_moving_leave.yaml, category: obstacle}
