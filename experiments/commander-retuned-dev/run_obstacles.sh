#!/usr/bin/env bash
# Issue #24's obstacle measurement: the dev obstacle suites (static and moving boxes, each
# scene's own detector profile, the kinematic arm), ATTEMPTS (default 5) per scene, on each
# commander at the gains run.sh picked for it (choice_COMMANDER.md), every method the held-out
# obstacle run has; then per commander the tables and the obstacle summary.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/commander-retuned-dev
methods=dct,ibvs,pbvs,predictive,predictive-obstacle,global-plan,global-plan-opt
for commander in legacy drake; do
  mapfile -t picks < <("$here/picks.sh" "$commander")
  rows=()
  for suite in obstacle_suite obstacle_moving_suite; do
    out=out/retuned_obstacles_${commander}_$suite
    dct-drake bench --suite "scenarios/$suite.yaml" --split dev --attempts "${ATTEMPTS:-5}" \
      --workers 2 --methods "$methods" --commander "$commander" "${picks[@]}" --out "$out"
    rows+=("$out/results.csv")
  done
  dest=$here/obstacles/$commander
  mkdir -p "$dest"
  { head -1 "${rows[0]}"; for f in "${rows[@]}"; do tail -n +2 "$f"; done; } > "$dest/results.csv"
  dct-drake results tables "$dest/results.csv" --reference dct > "$dest/table.md"
  python scripts/obstacle_runs.py --table "$dest/results.csv" > "$dest/obstacles.md"
done
