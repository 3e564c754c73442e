#!/usr/bin/env bash
# Trains the shipped models on the train split, resumably: HMD-NeMo, then the AvatarPoser
# baseline with the same budget (steps x batch). Re-running continues where it stopped.
# Usage: scripts/train.sh [STEPS] [DEVICE]   (defaults: 1200 cpu)
set -euo pipefail
cd "$(dirname "$0")/.."
steps=${1:-1200}
device=${2:-cpu}
bash scripts/setup.sh
prepared=.cache/train.safetensors
[[ -f $prepared ]] || ./target/release/nemo prepare --data .cache/motion --split train --out "$prepared"
export PYTHONPATH=python
for model in nemo avatarposer; do
  .venv/bin/python -m nemo_torch.train --prepared "$prepared" --model "$model" --out "runs/$model" --steps "$steps" --device "$device"
done
