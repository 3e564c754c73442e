#!/usr/bin/env bash
# nemo-v3 (2026-12-16, issue 13; shipped in commit 26b3cc4): the commands behind the v3 weights,
# in order.
# 1. HMD-NeMo: a warm restart from the nemo-v2 weights (mirror 0.5, hand drop-outs 0.5, peak
#    5e-4, cosine over 600 steps). It first ran on one thread beside builds and was stopped
#    after step 405, then resumed from its step-400 checkpoint on two threads (resuming restores
#    model, optimiser, step and sampler state; nemo-v3-log.csv holds steps 401-405 twice).
# 2. AvatarPoser: the same budget and augmentations from its avatarposer-v2 weights.
# 3. Ablation (not shipped): HMD-NeMo with mirroring alone, to measure what the drop-outs add
#    (nemo-v3-ablation-mirror-only-log.csv).
set -euo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=python
mkdir -p runs
# The v2 weights every run starts from: commit 509f8ec's tree still holds them (HMD-NeMo's from
# e922b0c, AvatarPoser's from ff23e74, both 2026-12-13).
git show 509f8ec:weights/nemo.pt > runs/v2-nemo.pt
git show 509f8ec:weights/avatarposer.pt > runs/v2-avatarposer.pt
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 600 --lr 5e-4 --seed 2 "$@"; }
train --model nemo --out runs/nemo-v3 --threads 2 --mirror 0.5 --hand-dropout 0.5 --init runs/v2-nemo.pt
train --model avatarposer --out runs/avatarposer-v3 --threads 2 --mirror 0.5 --hand-dropout 0.5 --init runs/v2-avatarposer.pt
train --model nemo --out runs/nemo-v3-mirror-only --threads 1 --mirror 0.5 --hand-dropout 0 --init runs/v2-nemo.pt
