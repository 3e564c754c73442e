#!/usr/bin/env bash
# After training: export the best checkpoints as the shipped weights, regenerate the golden
# fixtures from them, evaluate both models on the test split (MC and HT) into weights/metrics/,
# and keep the training curves beside the weights.
# Usage: scripts/release_weights.sh [--version nemo-vN --date YYYY-MM-DD] [--checkpoint best|last] [--avatarposer-checkpoint best|last] [THREADS]
# With --version the release is named: nemo.safetensors carries version, date and the commit it
# is made on in its metadata (nemo_torch.export), the runs are read from runs/nemo-vN/ and
# runs/avatarposer-vN/ (as weights/training/vN.sh writes them) and the curves are kept as
# weights/training/nemo-vN-* and avatarposer-vN-*. Without it: runs/nemo/, runs/avatarposer/,
# weights/training/nemo-* (unversioned: name the files before committing them).
# --checkpoint picks the run's file: best.pt (the lowest windowed validation loss, the default)
# or last.pt, for both models unless --avatarposer-checkpoint picks the baseline's apart; streamed
# validation, not the windowed loss, chooses each (model card).
# Then, with --version, what else a release re-records (as the nemo-v8 release, d6132aa, did by
# hand): the output bits and digests (NEMO_BLESS=1 on tests/golden.rs and nemo-cli's digest test),
# and the fit's effect table with its settling curve (scripts/fit_effect.sh, into
# runs/eval/VERSION-fit-effect: paste its table into BENCHMARKS.md; the curve is copied to
# docs/images/settling-curve.png), whose "none" rows must agree with the Python test metrics
# (nemo_torch.metrics_agree: two implementations of the network and the metrics check each
# other, and the release stops when they part). What stays by hand: the hidden-hand curve (its
# figure keeps older versions' curves beside the new ones: the model card's command, then
# merge), the model card's tables, CHANGELOG, DESIGN, docs/fit.md.
set -euo pipefail
cd "$(dirname "$0")/.."
threads=2 version= date= checkpoint=best ap_checkpoint=
while (($#)); do
  case $1 in
    --version) version=$2; shift 2 ;;
    --date) date=$2; shift 2 ;;
    --checkpoint) checkpoint=$2; shift 2 ;;
    --avatarposer-checkpoint) ap_checkpoint=$2; shift 2 ;;
    *) threads=$1; shift ;;
  esac
done
ap_checkpoint=${ap_checkpoint:-$checkpoint}
for c in "$checkpoint" "$ap_checkpoint"; do
  [[ $c == best || $c == last ]] || { echo "--checkpoint, --avatarposer-checkpoint: best or last, got $c" >&2; exit 2; }
done
export PYTHONPATH=python
py=.venv/bin/python
named=() suffix=
if [[ -n $version ]]; then
  [[ $version == nemo-v* ]] || { echo "--version: nemo-vN, got $version" >&2; exit 2; }
  [[ -n $date ]] || { echo "--version needs --date YYYY-MM-DD" >&2; exit 2; }
  named=(--version "$version" --date "$date" --commit-base "$(git rev-parse --short HEAD)")
  suffix=-${version#nemo-}
elif [[ -n $date ]]; then
  echo "--date needs --version" >&2; exit 2
fi
ap=()
[[ -f runs/avatarposer$suffix/$ap_checkpoint.pt ]] && ap=(--avatarposer "runs/avatarposer$suffix/$ap_checkpoint.pt")
$py -m nemo_torch.export --nemo "runs/nemo$suffix/$checkpoint.pt" "${ap[@]}" "${named[@]}" --out weights
$py -m nemo_torch.golden --weights weights/nemo.pt --prepared .cache/train.safetensors --out tests/golden
# The new weights against every golden test but the recorded bits (re-blessed below), before the
# half hour of evaluation: the bf16 drift bound is a property of the weights, and a release that
# breaks it must stop here, not in CI after it is committed.
echo "== the golden tests on the new weights =="
cargo test --release --quiet -p nemo-integration-tests --test golden -- --skip outputs_have_the_recorded_bits
mkdir -p weights/metrics weights/training
[[ -f .cache/test.safetensors ]] || ./target/release/nemo prepare --data .cache/motion --split test --out .cache/test.safetensors
for model in nemo avatarposer; do
  [[ -f weights/$model.pt ]] || continue
  for scenario in mc ht; do
    $py -m nemo_torch.eval --prepared .cache/test.safetensors --weights "weights/$model.pt" --scenario "$scenario" --threads "$threads" --json "weights/metrics/$model-$scenario.json"
  done
  [[ -f runs/$model$suffix/log.csv ]] || continue
  cp "runs/$model$suffix/log.csv" "weights/training/$model$suffix-log.csv"
  cp "runs/$model$suffix/curves.png" "weights/training/$model$suffix-curves.png"
done
[[ -n $version ]] || exit 0
echo "== output bits and digests, re-recorded for the new weights =="
NEMO_BLESS=1 cargo test --release --quiet -p nemo-integration-tests --test golden -- outputs_have_the_recorded_bits
NEMO_BLESS=1 cargo test --release --quiet -p nemo-cli --test digest
echo "== the fit's effect on test =="
bash scripts/fit_effect.sh --weights weights/nemo.pt --out "runs/eval/$version-fit-effect" --threads "$threads" \
  --title "$version weights"
cp "runs/eval/$version-fit-effect/settling-curve.png" docs/images/settling-curve.png
echo "== the network alone, measured twice: Python (weights/metrics) against Rust (the none rows) =="
for scenario in mc ht; do
  $py -m nemo_torch.metrics_agree "weights/metrics/nemo-$scenario.json" "runs/eval/$version-fit-effect/$scenario-none.json"
done
