#!/usr/bin/env bash
# The resting-box detour's margin (dct_tracker.detour_margin_m) chosen by a sweep on dev seeds
# (issue #23): dct on the four moving-obstacle scenes, 5 attempts per margin, the kinematic
# arm, each scene's own detector profile; then pick.py applies the rule fixed before the run.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/detour-margin-dev
for margin in ${MARGINS:-0.02 0.03 0.04 0.06 0.08}; do
  dct-drake bench --suite scenarios/obstacle_moving_suite.yaml --methods dct --split dev \
    --attempts "${ATTEMPTS:-5}" --workers 2 \
    --override "dct_tracker.detour_margin_m=$margin" --out "out/detour_margin_$margin"
done
python "$here/pick.py" out/detour_margin_* --csv "$here/results.csv" > "$here/table.md"
cat "$here/table.md"
