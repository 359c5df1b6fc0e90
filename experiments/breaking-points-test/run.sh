#!/usr/bin/env bash
# Issue #26: every Table I method's breaking point on every fault axis of `faults --to-break`
# (the shipped mixed_disturbance, the kinematic arm, 10 test-split seeds per level, the same
# for every method and level; each method on its own goal estimate: dct-paper the raw one,
# the others the shared filter), then its table and figure copied here. A re-run resumes
# from the trials under out/breaking.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/breaking-points-test
out=${OUT:-out/breaking}
if [ -z "${TABLES_ONLY:-}" ]; then
  dct-drake faults --to-break --split test --workers 2 \
    --methods dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan --out "$out"
fi
cp "$out/breaking_points.csv" "$out/breaking_levels.csv" "$out/breaking_points.png" "$here/"
dct-drake results breaking "$here/breaking_points.csv" --out "$here/breaking_points.md"
