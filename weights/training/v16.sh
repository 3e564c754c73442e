#!/usr/bin/env bash
# nemo-v16 experiment (issue 21 item 4): v14's recipe from the same start (the shipped v12
# weights, the release commit below) with one change for HMD-NeMo, its loss's weight on local
# rotations back to 1 (--rot-weight 1; v4 raised it to 2). The goals are on positions (MPJPE),
# MPJRE already beats the baseline's by 6-12 %, and v13 found a higher learning rate bought
# rotations rather than positions, so the question is whether weight moved to positions buys
# MPJPE. Seed 16 as v14, so v14 is its control. AvatarPoser's loss has no such weight, so its
# run would be v14's again: its equal-budget baseline stays avatarposer-v14. Selected on streamed
# validation only. NEMO_TRAIN_THREADS threads (default 1). Resumable: re-run to continue (a
# checkpoint every 40 steps).
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 7c9d303 v12
# The nemo case of warm_restart passes --rot-weight 2 first; the trainer keeps the last value.
warm_restart v16 v12 600 2e-4 16 nemo --rot-weight 1
