#!/usr/bin/env bash
# Table I on the test split (run once, on the commit named in README.md): every method on the
# shared goal estimate (dct-paper on the paper's raw goal), 20 scenarios x 10 attempts, the
# kinematic arm, 2 workers; then the tables, the paired differences against dct, the settling
# bounds and the scorecard. Re-running resumes from the trials stored under out/.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/table1-test
methods=dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan
for profile in learned_keypoints marker; do
  out=out/table1_test_$profile
  dct-drake bench --split test --attempts 10 --workers 2 --profile "$profile" \
    --methods "$methods" --reference dct --out "$out"
  mkdir -p "$here/$profile"
  cp "$out/results.csv" "$out/table.md" "$here/$profile/"
  dct-drake results bounds "$out/results.csv" > "$here/$profile/settling_bounds.txt"
done
dct-drake results scorecard \
  --table learned_keypoints=$here/learned_keypoints/results.csv \
  --table marker=$here/marker/results.csv --out "$here/scorecard.md"
