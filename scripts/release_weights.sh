#!/usr/bin/env bash
# After training: export the best checkpoints as the shipped weights, regenerate the golden
# fixtures from them, evaluate both models on the test split (MC and HT) into weights/metrics/,
# and keep the training curves beside the weights.
# Usage: scripts/release_weights.sh [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${1:-2}
export PYTHONPATH=python
py=.venv/bin/python
ap=()
[[ -f runs/avatarposer/best.pt ]] && ap=(--avatarposer runs/avatarposer/best.pt)
$py -m nemo_torch.export --nemo runs/nemo/best.pt "${ap[@]}" --out weights
$py -m nemo_torch.golden --weights weights/nemo.pt --prepared .cache/train.safetensors --out tests/golden
mkdir -p weights/metrics weights/training
[[ -f .cache/test.safetensors ]] || ./target/release/nemo prepare --data .cache/motion --split test --out .cache/test.safetensors
for model in nemo avatarposer; do
  [[ -f weights/$model.pt ]] || continue
  for scenario in mc ht; do
    $py -m nemo_torch.eval --prepared .cache/test.safetensors --weights "weights/$model.pt" --scenario "$scenario" --threads "$threads" --json "weights/metrics/$model-$scenario.json"
  done
  cp "runs/$model/log.csv" "weights/training/$model-log.csv"
  cp "runs/$model/curves.png" "weights/training/$model-curves.png"
done
