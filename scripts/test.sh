#!/usr/bin/env bash
# Every test, Rust and Python, on a fresh machine or a warm one (README.md names this command).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
source scripts/disk.sh
# Every test binary of the workspace (target/ grows to 2.8 GB) and nemo-bevy's own target/ (0.9 GB).
[[ -d crates/nemo-bevy/target/release ]] || need_disk 4 "the test builds (the workspace's and nemo-bevy's)"
if cargo fmt --version >/dev/null 2>&1; then
  echo "== cargo fmt --check =="
  cargo fmt --all --check
  cargo fmt --manifest-path crates/nemo-bevy/Cargo.toml --check
fi
echo "== cargo test =="
cargo test --workspace --release
# The Bevy plugin is its own workspace (own lock and target/). Its tests are headless, so CI
# builds it without the `window` feature (no renderer, no winit): BENCHMARKS.md has both times.
echo "== nemo-bevy: cargo test (headless) =="
cargo test --release --no-default-features --manifest-path crates/nemo-bevy/Cargo.toml
echo "== exports through the Khronos glTF Validator =="
bash scripts/check_exports.sh
echo "== pytest =="
.venv/bin/python -m pytest -q python/tests
