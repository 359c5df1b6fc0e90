#!/usr/bin/env bash
# Does the goal filter's restart rule carry the drake commander's extra band exits with learned
# keypoints? Four settings of the rule (the default; the at-rest model's hand-over after 10
# frames instead of 30; a restart after 10 disagreeing frames instead of 5; both), each with
# both commanders on dev seeds, attempt 0 of every Table I scenario, the kinematic arm, the
# three methods whose exits grew most or are the fastest baselines (dct, pbvs, predictive);
# then summarize.py (summary.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/restart-rule-dev
declare -A variants=(
  [default]=""
  [steady10]="--override goal_filter.min_steady_frames=10"
  [disagree10]="--override goal_filter.disagreement_frames=10"
  [both10]="--override goal_filter.min_steady_frames=10 --override goal_filter.disagreement_frames=10"
)
for name in default steady10 disagree10 both10; do
  # shellcheck disable=SC2086
  dct-drake bench --split dev --attempts "${ATTEMPTS:-1}" --workers 2 \
    --profile learned_keypoints --methods dct,pbvs,predictive --commander legacy,drake \
    ${variants[$name]} --out "out/restart_rule_dev/$name"
done
python "$here/summarize.py" out/restart_rule_dev default steady10 disagree10 both10 \
  > "$here/summary.md"
