#!/usr/bin/env bash
# Issue #24, deliverable 3: the planners on the drake commander, their paths now slowed for
# the Cartesian limits (19ef27f). The dev suite for global-plan on both profiles and the dev
# obstacle suites for global-plan and global-plan-opt (5 attempts a scene), the drake
# commander at its picks (commander-retuned-dev/choice_drake.md); the rows before the change
# are commander-retuned-dev's (learned_keypoints/, marker/, obstacles/drake/).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/planner-cartesian-limit-dev
mapfile -t picks < <(experiments/commander-retuned-dev/picks.sh drake)
for profile in learned_keypoints marker; do
  dct-drake bench --split dev --attempts 1 --workers 2 --profile "$profile" \
    --methods global-plan --commander drake "${picks[@]}" --out "out/twist_limit_$profile"
  cp "out/twist_limit_$profile/results.csv" "$here/results_$profile.csv"
done
rows=()
for suite in obstacle_suite obstacle_moving_suite; do
  dct-drake bench --suite "scenarios/$suite.yaml" --split dev --attempts 5 --workers 2 \
    --methods global-plan,global-plan-opt --commander drake "${picks[@]}" \
    --out "out/twist_limit_$suite"
  rows+=("out/twist_limit_$suite/results.csv")
done
{ head -1 "${rows[0]}"; for f in "${rows[@]}"; do tail -n +2 "$f"; done; } > "$here/results_obstacles.csv"
