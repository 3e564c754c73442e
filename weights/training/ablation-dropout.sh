#!/usr/bin/env bash
# The clean hand drop-out ablation (issue 21, item 4): HMD-NeMo from ONE starting point (the
# nemo-v6 run's last weights, runs/nemo-v6/last.pt: weights/training/v6.sh), three runs that
# differ only in the drop-out probability P (0, 0.25, 0.5): the same 120 steps, seed 7, peak lr
# 1e-4 (cosine), mirroring 0.5, v6's loss (rotations x2, jerk 0.01, re-entry 0.5), float32,
# one thread each. Compared on streamed validation (`nemo eval --subset validation`), never on
# test. Resumable: re-run with the same argument to continue (checkpoints every 40 steps).
#   bash weights/training/ablation-dropout.sh 0|0.25|0.5
set -euo pipefail
cd "$(dirname "$0")/../.."
p=${1:?drop-out probability: 0, 0.25 or 0.5}
export PYTHONPATH=python
.venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --model nemo \
  --out "runs/ablation-dropout-$p" --init runs/nemo-v6/last.pt \
  --steps 120 --lr 1e-4 --seed 7 --bf16 off --threads 1 --val-every 40 \
  --mirror 0.5 --hand-dropout "$p" --rot-weight 2 --jerk-weight 0.01 --reentry-weight 0.5
