#!/usr/bin/env bash
# nemo-v14 candidate (2026-12-24, issue 21 item 4: accuracy): a fourth full cycle of v10's
# recipe, from the shipped v12 weights (the release commit, below): 600 steps x 256 windows x 40
# frames, peak 2e-4, 50 warm-up steps, cosine, seed 16, mirror 0.5, hand drop-outs 0.25, HMD-NeMo
# with v4's loss (rotations x2); AvatarPoser at the same budget and augmentations. float32;
# NEMO_TRAIN_THREADS threads (default 1). Selected on streamed validation only. The three cycles
# before it gained 0.05 / 0.045 / 0.044 cm MPJPE under MC on streamed validation (HT 0.03 / 0.165
# / 0.031), and v13 (peak 4e-4, the one other change tried from v12) did not gain: this is also
# the control any further one-change experiment from v12 is measured against.
# Resumable: re-run to continue (checkpoints every 40 steps).
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 7c9d303 v12
warm_restart v14 v12 600 2e-4 16 "${1:-both}"
