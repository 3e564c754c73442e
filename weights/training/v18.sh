#!/usr/bin/env bash
# nemo-v18 (shipped 2026-12-24, issue 21 item 4; model card "nemo-v18, shipped"): v17's carried
# state (v16's recipe from the shipped v12 weights, seed 16, rotation weight 1, --carry-state)
# with its lanes drawn from a pool eight times the batch (--carry-pool 8,
# python/nemo_torch/lanes.py). v17 gives every batch row a lane of its own, so consecutive batches
# hold the same clips and Adam's momentum sees a fifth as many clips as with random windows (model
# card, "The v17 run"); drawn from 2,048 lanes, consecutive batches share an eighth of their
# clips, each lane's state computed by weights about eight steps old. v16 is its control.
# AvatarPoser has no state to carry: its equal-budget baseline stays avatarposer-v14. Selected on
# streamed validation only (its windowed validation loss, on fresh windows, is not comparable).
# NEMO_TRAIN_THREADS threads (default 1). Resumable: re-run to continue (a checkpoint every 40
# steps, the lanes' state in it).
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 7c9d303 v12
# The nemo case of warm_restart passes --rot-weight 2 first; the trainer keeps the last value.
warm_restart v18 v12 600 2e-4 16 nemo --rot-weight 1 --carry-state --carry-pool 8
