#!/usr/bin/env bash
# Issue #24's next screen: the shared goal filter's restart rule and hand-over, on dev seeds,
# both commanders in the same run. Four variants of goal_filter: the defaults
# (disagreement_frames 5, min_steady_frames 30), the at-rest model back after 10 frames, a
# restart only after 10 disagreeing frames, and both; each in a store of its own, the 20
# Table I scenarios, attempt 0, learned keypoints, dct, pbvs and predictive, the kinematic
# arm; then summarize.py over the four stores.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/restart-rule-dev
run() {
  local name=$1; shift
  dct-drake bench --split dev --attempts "${ATTEMPTS:-1}" --workers 2 \
    --profile learned_keypoints --methods dct,pbvs,predictive --commander legacy,drake \
    "$@" --out "out/restart_rule_dev_$name"
}
run default
run steady10 --override goal_filter.min_steady_frames=10
run disagree10 --override goal_filter.disagreement_frames=10
run both --override goal_filter.min_steady_frames=10 --override goal_filter.disagreement_frames=10
python "$here/summarize.py" out/restart_rule_dev_{default,steady10,disagree10,both} \
  > "$here/variants.md"
