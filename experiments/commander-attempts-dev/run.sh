#!/usr/bin/env bash
# Issue #24's bar with 5 attempts a scenario instead of 1: the methods that missed it on one
# attempt (commander-direction-dev; dct-keypoint, which behaves as dct there, left out for
# time), learned keypoints, kinematic arm, dev seeds (attempts 0-4). Legacy: dct, pbvs-ff and
# predictive at the legacy picks; drake: pbvs-ff and predictive at the drake picks, dct there
# without the feed-forward (the pairing a switch of the default would make).
set -euo pipefail
cd "$(dirname "$0")/../.."
mapfile -t legacy < <(experiments/commander-retuned-dev/picks.sh legacy)
mapfile -t drake < <(experiments/commander-retuned-dev/picks.sh drake)
bench() { dct-drake bench --split dev --attempts 5 --workers 2 --profile learned_keypoints "$@"; }
bench --methods dct,pbvs-ff,predictive --commander legacy "${legacy[@]}" \
  --out out/attempts_legacy
bench --methods pbvs-ff,predictive --commander drake "${drake[@]}" --out out/attempts_drake
bench --methods dct --commander drake "${drake[@]}" \
  --override dct_tracker.control_point_velocity=false --out out/attempts_drake_cpv
