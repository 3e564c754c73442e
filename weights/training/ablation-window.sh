#!/usr/bin/env bash
# Ablation (2026-12-21, issue 21 item 4): does a longer training window help the streamed
# metrics? Training windows start from a fresh state and are 40 frames (0.67 s) long, while the
# test split streams each clip for minutes and hides a hand for seconds at a time under HT
# (DESIGN.md, "Model selection on streamed validation clips": the windowed loss and the streamed
# metrics disagree). One change from one starting point: the shipped nemo-v8 weights (commit
# d6132aa; the runs of 2026-12-21 started from the same tensors, then in a candidate file), 120
# steps each, the same frames per step (256 x 40 = 64 x 160 = 10,240), peak lr 5e-5, cosine, seed 10, mirroring 0.5, drop-outs 0.25,
# v4's loss (rotations x2), float32, one thread. Validation windows stay 40 frames in both
# runs, so their loss curves compare. Judged on streamed validation:
#   nemo eval --split train --subset validation --scenario mc|ht --fit none --threads 1
# Usage: weights/training/ablation-window.sh 40|160   (resumable: re-run to continue)
set -euo pipefail
cd "$(dirname "$0")/../.."
window=${1:?window: 40 or 160}
case $window in
  40) batch=256 ;;
  160) batch=64 ;;
  *) echo "window: 40 or 160, got $window" >&2; exit 2 ;;
esac
source weights/training/common.sh
start_weights d6132aa v8
export PYTHONPATH=python
.venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --model nemo \
  --out "runs/nemo-ablation-window-$window" --init runs/v8-nemo.pt \
  --steps 120 --lr 5e-5 --seed 10 --bf16 off --mirror 0.5 --hand-dropout 0.25 --rot-weight 2 \
  --threads 1 --val-every 40 --window "$window" --batch "$batch"
