#!/usr/bin/env bash
# Issue #24 on the drake commander that keeps the twist's direction (joint_cap_scale), kinematic
# arm, dev seeds, the drake picks (commander-retuned-dev/choice_drake.md): the learned-keypoint
# dev suite for every Table I method, then dct and dct-keypoint with
# dct_tracker.control_point_velocity=false; the dev obstacle suites (5 attempts a scene) for
# the twist methods of the obstacle run, then dct without the feed-forward; the marker dev
# suite for the twist methods, then dct and dct-keypoint without the feed-forward. The rows as
# before are commander-retuned-dev's; the planners do not go through the commander
# (planner-cartesian-limit-dev has them).
set -euo pipefail
cd "$(dirname "$0")/../.."
mapfile -t picks < <(experiments/commander-retuned-dev/picks.sh drake)
cpv=(--override dct_tracker.control_point_velocity=false)
bench() { dct-drake bench --split dev --workers 2 --commander drake "${picks[@]}" "$@"; }
bench --attempts 1 --profile learned_keypoints --out out/direction_learned_keypoints \
  --methods dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan
bench --attempts 1 --profile learned_keypoints --methods dct,dct-keypoint "${cpv[@]}" \
  --out out/direction_cpv_learned_keypoints
for suite in obstacle_suite obstacle_moving_suite; do
  bench --suite "scenarios/$suite.yaml" --attempts 5 --out "out/direction_$suite" \
    --methods dct,ibvs,pbvs,predictive,predictive-obstacle
  bench --suite "scenarios/$suite.yaml" --attempts 5 --methods dct "${cpv[@]}" \
    --out "out/direction_cpv_$suite"
done
bench --attempts 1 --profile marker --out out/direction_marker \
  --methods dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive
bench --attempts 1 --profile marker --methods dct,dct-keypoint "${cpv[@]}" \
  --out out/direction_cpv_marker
# The kinematic/dynamic agreement (commander-retuned-dev's run_plant_modes.sh, drake only),
# then dct without the feed-forward.
mkdir -p experiments/commander-direction-dev/plant_modes
python benchmarks/compare_plant_modes.py --methods dct,pbvs --workers 2 --commander drake \
  "${picks[@]}" --csv experiments/commander-direction-dev/plant_modes/drake.csv 2>/dev/null \
  | tee experiments/commander-direction-dev/plant_modes/drake.txt
python benchmarks/compare_plant_modes.py --methods dct --workers 2 --commander drake \
  "${picks[@]}" "${cpv[@]}" --csv experiments/commander-direction-dev/plant_modes/drake_cpv.csv \
  2>/dev/null | tee experiments/commander-direction-dev/plant_modes/drake_cpv.txt
