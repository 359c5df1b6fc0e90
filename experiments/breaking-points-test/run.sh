#!/usr/bin/env bash
# Issue #26's breaking points on the test split: every Table I method, every axis of
# faults --to-break (10 attempts per level, seeds shared by all methods, kinematic arm), then
# the record's copies of its tables and figure. Resumable: a re-run reads the store OUT
# (default out/breaking) and goes on where it stopped; STORE_TAR, when set, is a store packed
# by an earlier, unfinished run, unpacked into OUT first.
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/breaking-points-test
out=${OUT:-out/breaking}
if [[ -n "${STORE_TAR:-}" && ! -d "$out/trials" ]]; then
  mkdir -p "$out" && tar -xJf "$STORE_TAR" -C "$out"
fi
# STORED_ONLY=1: run no trial, write the tables of the searches as far as the store goes (the
# command then exits 1 while a search is unfinished, which is not an error here).
status=0
dct-drake faults --to-break --split test --workers 2 \
  --methods dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan --out "$out" \
  ${STORED_ONLY:+--stored-only} || status=$?
if (( status != 0 )) && ! [[ -n "${STORED_ONLY:-}" && $status == 1 ]]; then
  exit "$status"
fi
cp "$out"/breaking_points.csv "$out"/breaking_levels.csv "$out"/breaking_points.png "$here/"
dct-drake results breaking "$here/breaking_points.csv" --out "$here/breaking_points.md"
