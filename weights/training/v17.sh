#!/usr/bin/env bash
# nemo-v17 experiment (issue 21 item 4): v16's recipe from the same start (the shipped v12
# weights, the release commit below; seed 16, HMD-NeMo's rotation weight 1) with one change,
# windows that continue each other (--carry-state, python/nemo_torch/lanes.py): each of the 256
# windows of a step continues its lane's window of the step before, from the state the network
# left it in, lanes walking whole clips from their first frame as a stream does. On validation
# the v16 weights were 0.6 cm worse under HT on the same frames cut as fresh 40-frame windows
# than streamed, so fresh windows train mostly a warm-up a stream has long finished. Same frames
# and work per step. v16 is its control. AvatarPoser has no state to carry: its equal-budget
# baseline stays avatarposer-v14. Selected on streamed validation only (its windowed validation
# loss, on fresh windows, is not comparable). NEMO_TRAIN_THREADS threads (default 1).
# Resumable: re-run to continue (a checkpoint every 40 steps, the lanes' state in it).
# Paused after step 121 (its step-120 checkpoint kept), on the wrong premise that its streamed
# validation at steps 80 and 120 was worse than a warm restart's usual; v16's replay to step 120
# shows the same rise (model card, "The v17 run"). Re-run to resume; v18.sh draws its lanes from
# a pool.
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 7c9d303 v12
# The nemo case of warm_restart passes --rot-weight 2 first; the trainer keeps the last value.
warm_restart v17 v12 600 2e-4 16 nemo --rot-weight 1 --carry-state
