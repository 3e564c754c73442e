#!/usr/bin/env bash
# nemo-v5 (2026-12-18, issue 21: hand tracking round 3): a warm restart of both models from the
# shipped nemo-v4 weights (commit 14a00cb), 300 steps each at equal budget and equal
# augmentations (mirror 0.5, hand drop-outs 0.25, peak 3e-4, cosine, seed 5). HMD-NeMo's loss
# keeps v4's (rotations x2) and adds two terms (losses.py; DESIGN.md "Losses"): the L1 between
# the prediction's and the truth's jerk (--jerk-weight, against the shimmer the jitter metric
# counts) and the joint-velocity L1 on the frames a hand comes back (--reentry-weight, against
# the network's snap). AvatarPoser keeps its published loss. One thread each, side by side
# (both cores; builds waited). float32 throughout (--bf16 off):
# on the AMD EPYC (Zen 3, no bf16 instructions) this run had, bf16 autocast made a step 18x
# slower (67 s vs 3.6 s for 64 windows, forward and backward, one thread); 300 steps because
# a float32 step of 256 windows takes about 14 s there. Resumable: re-run to continue.
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 14a00cb v4
export PYTHONPATH=python
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 300 --lr 3e-4 --seed 5 --bf16 off \
  --mirror 0.5 --hand-dropout 0.25 --threads 1 "$@"; }
case ${1:-both} in
  nemo) train --model nemo --out runs/nemo-v5 --rot-weight 2 --jerk-weight 0.01 --reentry-weight 0.5 --init runs/v4-nemo.pt ;;
  avatarposer) train --model avatarposer --out runs/avatarposer-v5 --init runs/v4-avatarposer.pt ;;
  both) "$0" nemo & "$0" avatarposer; wait ;;
esac
