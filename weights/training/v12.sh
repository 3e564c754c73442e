#!/usr/bin/env bash
# nemo-v12 candidate (2026-12-22, issue 21 item 4: accuracy): a third full cycle. v10 (600 steps
# at peak 2e-4 from v8's weights) gained 0.05 / 0.03 cm MPJPE (MC / HT) on streamed validation;
# v11, the same recipe again from v10's, gained 0.045 / 0.165 cm (AvatarPoser, its half of the
# cycle: 0.050 / 0.108 cm). This run is that recipe a third time from the shipped v11 weights (the
# release commit, below): 600 steps x 256 windows x 40 frames, peak 2e-4, 50 warm-up steps,
# cosine, seed 14 (new windows and drop-outs), mirror 0.5, hand drop-outs 0.25, HMD-NeMo with
# v4's loss (rotations x2); AvatarPoser at the same budget and augmentations. float32;
# NEMO_TRAIN_THREADS threads (default 1). Selected on streamed validation only.
# Resumable: re-run to continue (checkpoints every 40 steps); it spans sessions.
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 8f8c278 v11
warm_restart v12 v11 600 2e-4 14 "${1:-both}"
