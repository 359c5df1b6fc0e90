#!/usr/bin/env bash
# dct's eta choice held back while the goal estimate is unsure
# (dct_tracker.eta_confident_sigma_m): off and three thresholds, both commanders, learned
# keypoints, dev seeds, attempt 0 of every Table I scenario, the kinematic arm; then the
# restart-rule screen's summary table (summary.md).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/eta-confidence-dev
for sigma in 0 0.001 0.002 0.003; do
  dct-drake bench --split dev --attempts "${ATTEMPTS:-1}" --workers 2 \
    --profile learned_keypoints --methods dct --commander legacy,drake \
    --override "dct_tracker.eta_confident_sigma_m=$sigma" --out "out/eta_confidence_dev/$sigma"
done
python experiments/restart-rule-dev/summarize.py out/eta_confidence_dev 0 0.001 0.002 0.003 \
  > "$here/summary.md"
