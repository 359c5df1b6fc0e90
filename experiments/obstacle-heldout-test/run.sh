#!/usr/bin/env bash
# The held-out obstacle scenes (scenarios/obstacle_heldout_suite.yaml) on the test split, run
# once: every method on the shared goal estimate, the kinematic arm, each scene's own
# detector profile, ATTEMPTS (default 5) per scene (DETOUR_MARGIN: the margin the dev sweep
# chose, when it is not the default); then the tables, paired against dct.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/obstacle-heldout-test
out=out/obstacle_heldout_test
dct-drake bench --suite scenarios/obstacle_heldout_suite.yaml --split test \
  --attempts "${ATTEMPTS:-5}" --workers 2 \
  --methods dct,ibvs,pbvs,predictive,predictive-obstacle,global-plan,global-plan-opt \
  ${DETOUR_MARGIN:+--override "dct_tracker.detour_margin_m=$DETOUR_MARGIN"} --out "$out"
cp "$out/results.csv" "$here/"
dct-drake results tables "$here/results.csv" --reference dct > "$here/table.md"
python scripts/obstacle_runs.py --table "$here/results.csv" > "$here/obstacles.md"
python scripts/obstacle_runs.py --table "$here/results.csv" --by-scenario > "$here/by_scenario.md"
