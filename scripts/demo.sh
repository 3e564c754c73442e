#!/usr/bin/env bash
# The main job (README.md names this command): set everything up, then show the shipped
# HMD-NeMo weights animating the generated mannequin over the demo log, frame by frame, as an engine
# would — in a window when there is a display, otherwise recorded to .cache/demo/ — and print
# the metrics against the logs' ground truth (HT and MC). The test-split evaluation of both
# models is `nemo eval` / `python -m nemo_torch.eval` (see weights/README.md).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# Built on its own (not beside nemo-cli in setup.sh): the same feature set as `cargo test
# --workspace` would otherwise differ and compile the UI stack twice on CI.
cargo build --release --quiet -p nemo-viewer
mkdir -p .cache/demo
# lavapipe warns about a missing runtime directory on headless machines.
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
for log in demo/walk-ht.nemolog demo/walk-mc.nemolog; do
  ./target/release/nemo run --weights weights/nemo.pt --log "$log" --out ".cache/demo/$(basename "$log" .nemolog).body.jsonl"
  echo
done
if [[ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" && -z "${NEMO_DEMO_HEADLESS:-}" ]]; then
  echo "== nemo-viewer: demo/walk-ht.nemolog in a window (Space: play/pause; drop another .nemolog on it) =="
  exec ./target/release/nemo-viewer --log demo/walk-ht.nemolog --weights weights/nemo.pt
fi
echo "== no display: recording the viewer offscreen =="
./target/release/nemo-viewer --log demo/walk-ht.nemolog --weights weights/nemo.pt \
  --frame 300 --screenshot .cache/demo/walk-ht.png
./target/release/nemo-viewer --log demo/walk-ht.nemolog --weights weights/nemo.pt \
  --record .cache/demo/walk-ht.apng --width 320 --height 180 --record-fps 15
echo "animation: .cache/demo/walk-ht.apng (animated PNG; open it in a browser), screenshot: .cache/demo/walk-ht.png"
