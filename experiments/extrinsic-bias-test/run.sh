#!/usr/bin/env bash
# Table I under a hand-eye calibration bias (issue #23): every trial's perception believes the
# camera 3 mm and 1 deg off its true pose (a direction drawn per trial), the learned-keypoint
# detector, the test split, ATTEMPTS (default 2) per scenario, every Table I method on the
# shared goal estimate; then its tables, and the same attempts without the bias beside it
# (from experiments/table1-test/learned_keypoints/results.csv).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/extrinsic-bias-test
out=out/extrinsic_bias_test
dct-drake bench --split test --attempts "${ATTEMPTS:-2}" --workers 2 --profile learned_keypoints \
  --methods dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan \
  --override perception.noise.extrinsic_bias_position_m=0.003 \
  --override perception.noise.extrinsic_bias_angle_rad=0.01745 --out "$out"
cp "$out/results.csv" "$here/"
dct-drake results tables "$here/results.csv" --headline > "$here/headline.md"
dct-drake results tables "$here/results.csv" --reference dct > "$here/table.md"
python "$here/unbiased.py" experiments/table1-test/learned_keypoints/results.csv \
  "$here/results.csv" > "$here/unbiased_same_attempts.csv"
dct-drake results tables "$here/unbiased_same_attempts.csv" --headline > "$here/unbiased_headline.md"
