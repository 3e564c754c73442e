#!/usr/bin/env bash
# The main job (README.md names this command): set everything up, then run the shipped
# HMD-NeMo weights over the bundled demo logs frame by frame, as an engine would, printing
# the metrics against their ground truth. The test-split evaluation of both models is
# `nemo eval` / `python -m nemo_torch.eval` (see weights/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p .cache/demo
for log in demo/walk-ht.nemolog demo/walk-mc.nemolog; do
  ./target/release/nemo run --weights weights/nemo.pt --log "$log" --out ".cache/demo/$(basename "$log" .nemolog).body.jsonl"
  echo
done
