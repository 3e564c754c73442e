#!/usr/bin/env bash
# nemo-v4 (2026-12-16, issue 13; shipped in commit 14a00cb): one more warm restart of both
# models from the v3 weights (2,600 steps each), 600 steps each at equal budget and equal
# augmentations (mirror 0.5, hand drop-outs 0.25, peak 3e-4, cosine, seed 3). HMD-NeMo's loss
# weighs its local rotations twice (--rot-weight 2; was 1): v3 missed MPJRE under MC by 0.02°.
# One thread each, side by side, on the 2-core development machine.
set -euo pipefail
cd "$(dirname "$0")/../.."
# The v3 weights (commit 26b3cc4; b12eb7f's tree holds the same files), every run's start.
mkdir -p runs
for m in nemo avatarposer; do
  [[ -f runs/v3-$m.pt ]] || git show b12eb7f:weights/$m.pt > runs/v3-$m.pt
done
export PYTHONPATH=python
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 600 --lr 3e-4 --seed 3 \
  --mirror 0.5 --hand-dropout 0.25 --threads 1 "$@"; }
case ${1:-both} in
  nemo) train --model nemo --out runs/nemo-v4 --rot-weight 2 --init runs/v3-nemo.pt ;;
  avatarposer) train --model avatarposer --out runs/avatarposer-v4 --init runs/v3-avatarposer.pt ;;
  both) "$0" nemo & "$0" avatarposer; wait ;;
esac
