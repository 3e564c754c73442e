#!/usr/bin/env bash
# nemo-v13 candidate (2026-12-24, issue 21 item 4: accuracy): one change from v12's recipe, the
# peak learning rate. Three 600-step cycles at 2e-4 (v10-v12) each moved test MPJPE by about
# as much for AvatarPoser as for HMD-NeMo, so the >= 20 % margin stayed at 18-20 %. Both papers
# train at their own rates (HMD-NeMo 1e-3, AvatarPoser 1e-4); here both shared 2e-4. This run
# asks whether HMD-NeMo gains more from a higher peak: 4e-4, otherwise v12's recipe (600 steps x
# 256 windows x 40 frames, 50 warm-up steps, cosine, mirror 0.5, hand drop-outs 0.25, HMD-NeMo
# with rotations x2, float32), seed 15, from the shipped v12 weights (the release commit, below).
# AvatarPoser gets the same budget and augmentations at both peaks ("avatarposer": 4e-4 into
# runs/avatarposer-v13; "avatarposer-2e-4": runs/avatarposer-v13-2e-4), and each model keeps
# the one that is better on streamed validation, so the baseline has the wider choice.
# NEMO_TRAIN_THREADS threads (default 1). Resumable: re-run to continue (a checkpoint every 40
# steps).
# Result (model card, "The v13 run"): HMD-NeMo's streamed validation MPJPE +0.010 cm MC, -0.006 cm
# HT against v12 (a 2e-4 cycle gained -0.044 / -0.031); not taken, AvatarPoser's halves not run.
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 7c9d303 v12
case ${1:-both} in
  nemo|avatarposer) warm_restart v13 v12 600 4e-4 15 "$1" ;;
  avatarposer-2e-4) warm_restart v13-2e-4 v12 600 2e-4 15 avatarposer ;;
  both) warm_restart v13 v12 600 4e-4 15 both && warm_restart v13-2e-4 v12 600 2e-4 15 avatarposer ;;
  *) echo "v13.sh: nemo, avatarposer, avatarposer-2e-4 or both, got $1" >&2; exit 2 ;;
esac
