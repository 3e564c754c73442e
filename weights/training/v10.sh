#!/usr/bin/env bash
# nemo-v10 candidate (2026-12-22, issue 21 item 4: accuracy): is the budget the limit? v7 asked
# it with v4's recipe once more at peak 2e-4 and was judged at step 150 of its cosine (streamed
# validation 2.32 / 4.53 cm, the peak lr undoing the converged weights first) before its
# checkpoints were lost; v8 and v9, polishes at 5e-5, gained 0.03 and then 0.003 cm MC. This run
# finishes v7's question from the shipped v8 weights (commit d6132aa): 600 steps x 256 windows
# x 40 frames, peak 2e-4, 50 warm-up steps, cosine, seed 12, mirror 0.5, hand drop-outs 0.25,
# HMD-NeMo with v4's loss (rotations x2); AvatarPoser at the same budget and augmentations.
# float32, one thread, HMD-NeMo first and AvatarPoser after it, so the second core stays free
# for builds. Selected on streamed validation only. Resumable: re-run to continue (checkpoints
# every 40 steps); it spans sessions (HMD-NeMo ~24 s a step on the AMD EPYC, AvatarPoser ~14 s).
# NEMO_TRAIN_THREADS=2 runs it on two threads: the same recipe, other bits (a session too short
# for the one-thread run; the model card says which log the shipped weights came from).
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights d6132aa v8
warm_restart v10 v8 600 2e-4 12 "${1:-both}"
