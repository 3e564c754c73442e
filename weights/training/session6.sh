#!/usr/bin/env bash
# Session 6 (issue 13): one more warm restart of both models from the weights session 5
# shipped (2,600 steps each), 600 steps each at equal budget and equal augmentations
# (mirror 0.5, hand drop-outs 0.25, peak 3e-4, cosine, seed 3). HMD-NeMo's loss weighs its
# local rotations twice (--rot-weight 2; was 1): session 5 missed MPJRE under MC by 0.02°.
# One thread each, side by side, on the 2-core development machine.
set -euo pipefail
cd "$(dirname "$0")/../.."
# The weights session 5 shipped (commit b12eb7f), every run's start.
mkdir -p runs
for m in nemo avatarposer; do
  [[ -f runs/shipped-s5-$m.pt ]] || git show b12eb7f:weights/$m.pt > runs/shipped-s5-$m.pt
done
export PYTHONPATH=python
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 600 --lr 3e-4 --seed 3 \
  --mirror 0.5 --hand-dropout 0.25 --threads 1 "$@"; }
case ${1:-both} in
  nemo) train --model nemo --out runs/nemo-s6 --rot-weight 2 --init runs/shipped-s5-nemo.pt ;;
  avatarposer) train --model avatarposer --out runs/avatarposer-s6 --init runs/shipped-s5-avatarposer.pt ;;
  both) "$0" nemo & "$0" avatarposer; wait ;;
esac
