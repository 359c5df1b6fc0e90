#!/usr/bin/env bash
# Issue #24's dct jitter record: the learned-keypoint dev suite with
# dct_tracker.control_point_velocity=false for dct and dct-keypoint on both commanders
# (attempt 0, the kinematic arm); the rows as before are commander-retuned-dev's (the same
# trial code).
set -euo pipefail
cd "$(dirname "$0")/../.."
dct-drake bench --split dev --attempts 1 --workers 2 --profile learned_keypoints \
  --methods dct,dct-keypoint --commander legacy,drake \
  --override dct_tracker.control_point_velocity=false --out out/cpv_learned_keypoints
cp out/cpv_learned_keypoints/results.csv experiments/dct-jitter-dev/results_learned_keypoints.csv
