#!/usr/bin/env bash
# The main job (README.md names this command): set everything up, prepare the test split and
# print the shipped weights' metrics, HMD-NeMo and the AvatarPoser baseline, MC and HT.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
prepared=.cache/test.safetensors
./target/release/nemo prepare --data .cache/motion --split test --out "$prepared"
export PYTHONPATH=python
for weights in weights/nemo.pt weights/avatarposer.pt; do
  for scenario in mc ht; do
    .venv/bin/python -m nemo_torch.eval --prepared "$prepared" --weights "$weights" --scenario "$scenario"
  done
done
