#!/usr/bin/env bash
# Ablation (2026-12-22, issue 21 item 4): how much of the v9 candidate's gain over v8 (streamed
# validation MPJPE -0.003 cm MC, -0.024 cm HT) is the seed? The 40-frame control of
# ablation-window.sh again, with one change: the seed (which windows, drop-outs and mirrorings
# each step draws). Judged like it:
#   nemo eval --weights runs/nemo-ablation-seed-N/last.pt --split train --subset validation --scenario mc|ht --fit none
# Usage: weights/training/ablation-seed.sh SEED   (resumable: re-run to continue)
set -euo pipefail
cd "$(dirname "$0")/../.."
seed=${1:?seed}
source weights/training/common.sh
start_weights d6132aa v8
export PYTHONPATH=python
.venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --model nemo \
  --out "runs/nemo-ablation-seed-$seed" --init runs/v8-nemo.pt \
  --steps 120 --lr 5e-5 --seed "$seed" --bf16 off --mirror 0.5 --hand-dropout 0.25 --rot-weight 2 \
  --threads 1 --val-every 40 --window 40 --batch 256
