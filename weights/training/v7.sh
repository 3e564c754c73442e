#!/usr/bin/env bash
# nemo-v7 candidate (2026-12-18, issue 21 item 4: accuracy): v4's own recipe once more, from the
# shipped v4 weights (commit 14a00cb): 600 steps each at equal budget and equal augmentations
# (mirror 0.5, hand drop-outs 0.25, peak 2e-4, cosine, seed 8), HMD-NeMo with v4's loss
# (rotations x2, no jerk or re-entry term: the ablation showed both cost MPJPE, and the
# session's re-entry easing now takes the snap away without it). v3 -> v4 by this recipe gained
# 0.11 cm MPJPE under MC; whether a second round gains is what this run measures, on
# validation only. float32, one thread each, side by side on the 2-core machine. Resumable:
# re-run to continue (checkpoints every 50 steps).
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 14a00cb v4
export PYTHONPATH=python
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 600 --lr 2e-4 --seed 8 \
  --bf16 off --mirror 0.5 --hand-dropout 0.25 --threads 1 --val-every 50 "$@"; }
case ${1:-both} in
  nemo) train --model nemo --out runs/nemo-v7 --rot-weight 2 --init runs/v4-nemo.pt ;;
  avatarposer) train --model avatarposer --out runs/avatarposer-v7 --init runs/v4-avatarposer.pt ;;
  both) "$0" nemo & "$0" avatarposer; wait ;;
esac
