#!/usr/bin/env bash
# nemo-v8 candidate (2026-12-21, issue 21 item 4: accuracy): a gentle polish of the shipped v4
# weights (commit 14a00cb) at a quarter of v4's peak learning rate. v7 (v4's recipe once more,
# peak 2e-4) was worse than v4 in the middle of its run (streamed validation MPJPE 2.32 / 4.53 cm
# at step 150 against v4's 2.09 / 4.26: the peak lr undoes the converged weights first), and its
# checkpoints did not survive the session, so this run asks the cheaper question: does a low-lr
# cosine tail alone gain? Both models at equal budget and augmentations (300 steps x 256 windows,
# mirror 0.5, hand drop-outs 0.25, peak 5e-5, cosine, seed 9), HMD-NeMo with v4's loss
# (rotations x2). float32, one thread, HMD-NeMo first and AvatarPoser after it, so the second
# core stays free for builds. Selected on streamed validation only. Resumable: re-run to continue
# (checkpoints every 50 steps).
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 14a00cb v4
export PYTHONPATH=python
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 300 --lr 5e-5 --seed 9 \
  --bf16 off --mirror 0.5 --hand-dropout 0.25 --threads 1 --val-every 50 "$@"; }
case ${1:-both} in
  nemo) train --model nemo --out runs/nemo-v8 --rot-weight 2 --init runs/v4-nemo.pt ;;
  avatarposer) train --model avatarposer --out runs/avatarposer-v8 --init runs/v4-avatarposer.pt ;;
  both) "$0" nemo && "$0" avatarposer ;;
esac
