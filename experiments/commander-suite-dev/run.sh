#!/usr/bin/env bash
# Issue #24's measurement: the two commanders in the same run, on dev seeds, both detector
# profiles, every Table I method on the shared goal estimate (dct-paper on its raw goal), the
# whole Table I suite, the kinematic arm; ATTEMPTS (default 1) per scenario; then per profile
# the commanders side by side (summarize.py), one table per commander and each commander's
# settling times against the per-trial physical bound.
# About 16 min per 100 trials on this 2-core machine when nothing else runs.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/commander-suite-dev
methods=dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan
for profile in learned_keypoints marker; do
  out=out/commander_suite_dev_$profile
  dct-drake bench --split dev --attempts "${ATTEMPTS:-1}" --workers 2 --profile "$profile" \
    --methods "$methods" --commander legacy,drake --out "$out"
  python "$here/summarize.py" "$profile" "$out" > /dev/null
  experiments/commander-suite-dev/tables.sh "$here/$profile"
done
