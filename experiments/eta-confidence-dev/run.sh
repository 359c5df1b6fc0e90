#!/usr/bin/env bash
# dct's eta choice held back while the goal estimate is unsure
# (dct_tracker.eta_confident_sigma_m S, m), at any distance or only within
# dct_tracker.eta_confident_radius_m R (m) of the goal: off, three thresholds at any distance,
# two thresholds by two radii; both commanders, learned keypoints, dev seeds, attempt 0 of
# every Table I scenario, the kinematic arm; then the restart-rule screen's summary table
# (summary.md; a setting is named S or S_rR).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/eta-confidence-dev
settings=(0 0.001 0.002 0.003 0.002_r0.02 0.002_r0.05 0.003_r0.02 0.003_r0.05)
for name in "${settings[@]}"; do
  sigma=${name%%_r*}
  radius=0
  [[ $name == *_r* ]] && radius=${name##*_r}
  overrides=(--override "dct_tracker.eta_confident_sigma_m=$sigma")
  # The runs without a radius were made before the field existed: their trials stay theirs.
  [[ $radius != 0 ]] && overrides+=(--override "dct_tracker.eta_confident_radius_m=$radius")
  dct-drake bench --split dev --attempts "${ATTEMPTS:-1}" --workers 2 \
    --profile learned_keypoints --methods dct --commander legacy,drake \
    "${overrides[@]}" --out "out/eta_confidence_dev/$name"
done
python experiments/restart-rule-dev/summarize.py out/eta_confidence_dev "${settings[@]}" \
  > "$here/summary.md"
