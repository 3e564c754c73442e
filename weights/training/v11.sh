#!/usr/bin/env bash
# nemo-v11 candidate (2026-12-22, issue 21 item 4: accuracy): does a second full cycle still
# gain? v10 (600 steps at peak 2e-4 from v8's weights) gained 0.05 cm MC and 0.03 cm HT on
# streamed validation, 0.05 / 0.08 cm on test; v8 and v9, polishes at 5e-5, gained 0.03 and
# 0.003 cm. This run repeats v10's recipe from the shipped v10 weights (the release commit,
# below): 600 steps x 256 windows x 40 frames, peak 2e-4, 50 warm-up steps, cosine, seed 13
# (v10: 12, so the windows and drop-outs are new draws), mirror 0.5, hand drop-outs 0.25,
# HMD-NeMo with v4's loss (rotations x2); AvatarPoser at the same budget and augmentations.
# float32; NEMO_TRAIN_THREADS threads (default 1). Selected on streamed validation only.
# Resumable: re-run to continue (checkpoints every 40 steps); it spans sessions.
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 84fe717 v10
warm_restart v11 v10 600 2e-4 13 "${1:-both}"
