#!/usr/bin/env bash
# Issue #24's kinematic/dynamic agreement on each commander at the gains run.sh picked for it:
# benchmarks/compare_plant_modes.py over the Table I suite, dev attempt 0, dct and pbvs (the
# methods of experiments/plant-modes-dev), each scenario's detector; one text and one CSV per
# commander.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/commander-retuned-dev
mkdir -p "$here/plant_modes"
for commander in legacy drake; do
  mapfile -t picks < <("$here/picks.sh" "$commander")
  python benchmarks/compare_plant_modes.py --methods dct,pbvs --workers 2 \
    --commander "$commander" "${picks[@]}" --csv "$here/plant_modes/$commander.csv" \
    2>/dev/null | tee "$here/plant_modes/$commander.txt"
done
