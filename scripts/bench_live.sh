#!/usr/bin/env bash
# nemo live's latency and output rate (issue 20; BENCHMARKS.md "nemo live"): a 90 Hz sender on
# loopback (examples/stream_log.rs) for SECONDS, nemo live --listen on one thread with the fit
# on, bundles to a port with no receiver. Prints nemo live's summary: the median and p99 time
# from a datagram's arrival to the send of the bundle it completed, and the output intervals.
# Usage: scripts/bench_live.sh [SECONDS] [FIT] [EXTRA nemo live FLAGS, e.g. --bf16]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60} fit=${2:-auto}
extra=("${@:3}")
cargo build --release --quiet -p nemo-cli -p nemo-avatar --example stream_log
out=.cache/bench-live && mkdir -p "$out"
./target/release/nemo live --weights weights/nemo.pt --listen 127.0.0.1:9310 --osc 127.0.0.1:9311 --fit "$fit" \
  --trackers hip,chest,feet,knees,elbows --seconds $((seconds + 3)) --status-every 10 --stats-json "$out/stats-$fit.json" "${extra[@]}" &
live=$!
sleep 1.5
./target/release/examples/stream_log demo/walk-ht.nemolog 127.0.0.1:9310 90 "$seconds"
wait $live
lscpu | grep -E "Model name|L3"
