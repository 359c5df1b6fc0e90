#!/usr/bin/env bash
# The tables of one profile's folder DIR (results_legacy.csv, results_drake.csv, written by
# summarize.py): per commander, Table I's tables paired against dct (table_COMMANDER.md) and
# the settling times against the per-trial physical bound (settling_bounds_COMMANDER.txt).
set -euo pipefail
dir=$1
for commander in legacy drake; do
  csv=$dir/results_$commander.csv
  dct-drake results tables "$csv" --reference dct > "$dir/table_$commander.md"
  dct-drake results bounds "$csv" > "$dir/settling_bounds_$commander.txt"
done
