#!/usr/bin/env bash
# Issue #24: each commander with gains tuned for it. Every tuned method's one parameter is
# re-tuned per commander with the first tuning's rule and effort (tune_methods.py --grid
# around-defaults: half, one and twice today's default, on 8 dev scenarios x 2 attempts x 2
# profiles), then the whole dev suite runs on each commander at its own picks, both profiles,
# and summarize.py sets the two side by side. Resumable (every store under out/).
set -euo pipefail
cd "$(dirname "$0")/../.."
here=experiments/commander-retuned-dev
methods=dct,dct-paper,dct-keypoint,ibvs,pbvs,pbvs-ff,predictive,global-plan
for commander in legacy drake; do
  python benchmarks/tune_methods.py --commander "$commander" --grid around-defaults \
    --workers 2 --out "out/retune_$commander"
  cp "out/retune_$commander/choice.md" "$here/choice_$commander.md"
  cp "out/retune_$commander/rows.csv" "$here/tuning_rows_$commander.csv"
done
for commander in legacy drake; do
  mapfile -t picks < <("$here/picks.sh" "$commander")
  for profile in learned_keypoints marker; do
    dct-drake bench --split dev --attempts 1 --workers 2 --profile "$profile" \
      --methods "$methods" --commander "$commander" "${picks[@]}" \
      --out "out/retuned_${commander}_$profile"
  done
done
for profile in learned_keypoints marker; do
  python experiments/commander-suite-dev/summarize.py "$profile" \
    "out/retuned_legacy_$profile" "out/retuned_drake_$profile" --dest "$here/$profile" > /dev/null
  experiments/commander-suite-dev/tables.sh "$here/$profile"
done
