#!/usr/bin/env bash
# Session 5 (issue 13): the commands behind the shipped weights of 2026-12-16, in order.
# 1. HMD-NeMo: session 4's warm restart from the session-3 weights (mirror 0.5, hand drop-outs
#    0.5, peak 5e-4, cosine over 600 steps), resumed from its checkpoint at step 405 on two
#    threads (resuming restores model, optimiser, step and sampler state).
# 2. AvatarPoser: the same budget and augmentations from its session-3 weights.
# 3. Ablation (not shipped): HMD-NeMo with mirroring alone, to measure what the drop-outs add.
set -euo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=python
# The session-3 weights every run starts from (the last commit that shipped them).
git show 509f8ec:weights/nemo.pt > runs/session3-nemo.pt
git show 509f8ec:weights/avatarposer.pt > runs/session3-avatarposer.pt
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 600 --lr 5e-4 --seed 2 "$@"; }
train --model nemo --out runs/nemo-s4 --threads 2 --mirror 0.5 --hand-dropout 0.5 --init runs/session3-nemo.pt
train --model avatarposer --out runs/avatarposer-s4 --threads 2 --mirror 0.5 --hand-dropout 0.5 --init runs/session3-avatarposer.pt
train --model nemo --out runs/nemo-s5-mirror-only --threads 1 --mirror 0.5 --hand-dropout 0 --init runs/session3-nemo.pt
