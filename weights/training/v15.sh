#!/usr/bin/env bash
# nemo-v15 experiment (issue 21 item 4: HT is where the goals are furthest off): v14's recipe
# from the same start (the shipped v12 weights, the release commit below) with one change,
# --ht-fraction 0.75 (three HT windows in four instead of one in two), seed 16 as v14, so v14 is
# its control. Both models get the change (equal budget and the same data mix). The windowed
# validation loss stays on the fixed 50/50 windows (train.py), comparable with v14's. Selected
# on streamed validation only. NEMO_TRAIN_THREADS threads (default 1). Resumable: re-run to
# continue (a checkpoint every 40 steps). Result (2026-12-24): not taken, MC worse and HT level on
# streamed validation (model card, "The v15 run").
set -euo pipefail
cd "$(dirname "$0")/../.."
source weights/training/common.sh
start_weights 7c9d303 v12
warm_restart v15 v12 600 2e-4 16 "${1:-both}" --ht-fraction 0.75
