#!/usr/bin/env bash
# The gains run.sh picked for COMMANDER, one bench option a line, from choice_COMMANDER.md:
# "- pbvs: `baselines.pbvs_gain` = 8" -> --override=baselines.pbvs_gain=8
set -euo pipefail
sed -n 's/^- [a-z-]*: `\([^`]*\)` = \(.*\)$/--override=\1=\2/p' \
  "$(dirname "$0")/choice_$1.md"
