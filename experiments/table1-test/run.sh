#!/usr/bin/env bash
# Table I on the test split, run once: every method on the shared goal estimate (dct-paper on
# the paper's raw goal), the paper's 20 scenarios, the kinematic arm, 2 workers; the same
# trials with every method on the raw goal (the credit table); then the tables, the paired
# differences against dct, the settling bounds and the scorecard. ATTEMPTS (default 10) per
# scenario on the shared estimate, RAW_ATTEMPTS (default: ATTEMPTS) on the raw goal; PROFILES
# (default: both) the detector profiles. A re-run resumes from the trials under out/.
# TABLES_ONLY=1 runs no trial: the tables from the stores' results.csv under OUT_ROOT
# (default out), e.g. stores a run in another worktree left (a store resumes only from its
# own checkout: the scenarios' digests key its trials). RECORD (default this folder) is where
# the tables go and names the stores (out/<record's name>_<profile>); RAW_ATTEMPTS=0 runs no
# raw-goal trial (no credit table).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=${RECORD:-experiments/table1-test}
store=$(basename "$here" | tr - _)
attempts=${ATTEMPTS:-10}
raw_attempts=${RAW_ATTEMPTS:-$attempts}
methods=dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan
raw_methods=dct,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan
for profile in ${PROFILES:-learned_keypoints marker}; do
  out=${OUT_ROOT:-out}/${store}_$profile
  dest=$here/$profile
  mkdir -p "$dest"
  if [ -z "${TABLES_ONLY:-}" ]; then
    dct-drake bench --split test --attempts "$attempts" --workers 2 --profile "$profile" \
      --methods "$methods" --out "$out"
    if [ "$raw_attempts" != 0 ]; then
      dct-drake bench --split test --attempts "$raw_attempts" --workers 2 \
        --profile "$profile" --estimator raw --methods "$raw_methods" --out "${out}_raw"
    fi
  fi
  cp "$out/results.csv" "$out/error_vs_time.png" "$out/paths_3d.png" \
    "$out/success_by_category.png" "$dest/"
  dct-drake results tables "$dest/results.csv" --reference dct > "$dest/table.md"
  dct-drake results tables "$dest/results.csv" --headline > "$dest/headline.md"
  dct-drake results bounds "$dest/results.csv" --csv "$dest/settling_bounds.csv" \
    > "$dest/settling_bounds.txt"
  if [ "$raw_attempts" != 0 ]; then
    cp "${out}_raw/results.csv" "$dest/results_raw.csv"
    dct-drake results credit "$dest/results.csv" "$dest/results_raw.csv" \
      --methods "$raw_methods" --out "$dest/credit.md"
  fi
done
# The scorecard reads both profiles' tables here, whichever of them this run made.
tables=()
for profile in learned_keypoints marker; do
  if [ -f "$here/$profile/results.csv" ]; then
    tables+=(--table "$profile=$here/$profile/results.csv")
  fi
done
dct-drake results scorecard "${tables[@]}" \
  --obstacles heldout=experiments/obstacle-heldout-test/results.csv --out "$here/scorecard.md"
