#!/usr/bin/env bash
# Issue #24's bar for the methods that feed the goal's twist forward, with the shared
# estimate's twist shrunk (goal_filter.twist_shrinkage=true): learned keypoints, kinematic
# arm, dev seeds (attempts 0-4), the drake picks of commander-retuned-dev, dct without its
# feed-forward. The legacy and unshrunk drake trials of dct, pbvs-ff and predictive are
# commander-attempts-dev's; global-plan's legacy trials are run here. Then the marker detector
# and the other methods.
set -euo pipefail
cd "$(dirname "$0")/../.."
mapfile -t legacy < <(experiments/commander-retuned-dev/picks.sh legacy)
mapfile -t drake < <(experiments/commander-retuned-dev/picks.sh drake)
# Legacy as it was before the switch (on 346426c, where these ran, both were the defaults).
legacy+=(--override dct_tracker.control_point_velocity=true
         --override goal_filter.twist_shrinkage=false)
bench() { dct-drake bench --split dev --attempts 5 --workers 2 --profile learned_keypoints "$@"; }
bench --methods pbvs-ff,predictive,dct,global-plan --commander drake "${drake[@]}" \
  --override goal_filter.twist_shrinkage=true \
  --override dct_tracker.control_point_velocity=false --out out/shrink_drake
bench --methods global-plan --commander legacy "${legacy[@]}" --out out/shrink_legacy_gp
# The marker detector, attempts 0-1: the twist readers on drake with and without the shrinkage.
marker() { dct-drake bench --split dev --attempts 2 --workers 2 --profile marker \
  --methods pbvs-ff,predictive,dct,global-plan --commander drake "${drake[@]}" \
  --override dct_tracker.control_point_velocity=false "$@"; }
marker --override goal_filter.twist_shrinkage=true --out out/shrink_marker
marker --override goal_filter.twist_shrinkage=false --out out/unshrunk_marker
# The methods that read no twist (and dct-keypoint, which reads it as dct does), on both
# commanders with the switch's settings, learned keypoints, attempts 0-4: the bar for all.
bench --methods ibvs,pbvs,dct-keypoint --commander legacy "${legacy[@]}" --out out/rest_legacy
bench --methods ibvs,pbvs,dct-keypoint --commander drake "${drake[@]}" \
  --override goal_filter.twist_shrinkage=true \
  --override dct_tracker.control_point_velocity=false --out out/rest_drake
