#!/usr/bin/env bash
# nemo-v6 (2026-12-18, issue 21: hand tracking round 3, second run): continues the nemo-v5
# candidate (weights/training/v5.sh: 300 steps from nemo-v4 with the jerk and re-entry terms,
# which halved the network's re-entry jump and cut jitter but cost 0.07 / 0.29 cm of MPJPE on
# validation) for 360 more steps at half v5's peak learning rate (1.5e-4, cosine, seed 6),
# the same loss and augmentations, so the new terms stay and the accuracy has time to come
# back. AvatarPoser continues its v5 run the same 360 steps (equal budget: 3,860 steps each
# from scratch). float32 (--bf16 off; see v5.sh), one thread each. The v5 runs' folders must
# be in runs/ (they are not committed; their logs are weights/training/*-v5-log.csv).
# Resumable: re-run to continue. Finished 2026-12-18 (logs weights/training/*-v6-*); evaluated
# on validation and not shipped: MPJPE still worse than v4's (the model card, "nemo-v6").
set -euo pipefail
cd "$(dirname "$0")/../.."
export PYTHONPATH=python
train() { .venv/bin/python -m nemo_torch.train --prepared .cache/train.safetensors --steps 360 --lr 1.5e-4 --seed 6 --bf16 off \
  --mirror 0.5 --hand-dropout 0.25 --threads 1 "$@"; }
case ${1:-both} in
  nemo) train --model nemo --out runs/nemo-v6 --rot-weight 2 --jerk-weight 0.01 --reentry-weight 0.5 --init runs/nemo-v5/last.pt ;;
  avatarposer) train --model avatarposer --out runs/avatarposer-v6 --init runs/avatarposer-v5/last.pt ;;
  both) "$0" nemo & "$0" avatarposer; wait ;;
esac
