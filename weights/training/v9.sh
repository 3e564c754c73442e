#!/usr/bin/env bash
# nemo-v9 candidate (2026-12-21, issue 21 item 4): 120 more steps of v8's polish for both models
# at equal budget and augmentations (256 windows x 40 frames, peak lr 5e-5, cosine, seed 10,
# mirroring 0.5, drop-outs 0.25; HMD-NeMo with v4's loss, rotations x2), from the shipped v8
# weights (commit d6132aa). HMD-NeMo's run is the 40-frame control of ablation-window.sh: it is
# run (or resumed) there and its folder copied to runs/nemo-v9, where release_weights.sh reads
# it. On streamed validation it gained 0.003 / 0.024 cm MPJPE (MC / HT) over v8; not evaluated
# on test. Resumable: re-run to continue (checkpoints every 40 steps).
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights d6132aa v8
export PYTHONPATH=python
case ${1:-both} in
  nemo)
    bash weights/training/ablation-window.sh 40
    rm -rf runs/nemo-v9 && cp -r runs/nemo-ablation-window-40 runs/nemo-v9 ;;
  avatarposer)
    .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --model avatarposer \
      --out runs/avatarposer-v9 --init runs/v8-avatarposer.pt --steps 120 --lr 5e-5 --seed 10 \
      --bf16 off --mirror 0.5 --hand-dropout 0.25 --threads 1 --val-every 40 ;;
  both) "$0" nemo && "$0" avatarposer ;;
esac
