#!/usr/bin/env bash
# Sets up everything once on a fresh machine: the data cache, the Python environment, the
# release build. Idempotent; later calls return quickly.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${NEMO_SHARED:-../shared}
source scripts/disk.sh
# A fresh Python environment: PyTorch from PyPI with its CUDA libraries, 6.4 GB installed and
# 8.5 GB while pip unpacks; the release build of the CLI and the C ABI, under 1 GB.
[[ -x .venv/bin/python ]] || need_disk 10 "the Python environment (PyTorch with its CUDA libraries)"
[[ -x target/release/nemo ]] || need_disk 1 "the release build"
bash "$shared/data/unpack.sh" .cache
if [[ ! -x .venv/bin/python ]] || ! .venv/bin/python -c "import torch, safetensors, numpy, tqdm, matplotlib, pytest, pythonosc" 2>/dev/null; then
  python3 -m venv .venv
  .venv/bin/pip install --quiet --no-cache-dir --disable-pip-version-check -e "python[test]"
fi
# The viewer renders offscreen on Mesa's software Vulkan (lavapipe) where there is no GPU; CI
# runs as root on a clean Debian machine, so install it there once (skipped when present).
if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 && command -v apt-get >/dev/null && [[ $(id -u) == 0 ]]; then
  echo "== installing Mesa's software renderers (mesa-vulkan-drivers) =="
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
    mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null
fi
# The Khronos glTF Validator, which checks nemo's glTF exports (scripts/check_exports.sh).
if [[ ! -d .cache/gltf-validator/node_modules/gltf-validator ]]; then
  command -v npm >/dev/null || { echo "setup: npm (node 20) is needed for the glTF validator" >&2; exit 1; }
  mkdir -p .cache/gltf-validator
  npm install --silent --no-audit --no-fund --prefix .cache/gltf-validator gltf-validator@2.0.0-dev.3.10
fi
cargo build --release --quiet -p nemo-cli
# The C ABI (target/release/libnemo_capi.{so,a}) and the frames its Python test replays.
cargo build --release --quiet -p nemo-capi --lib --example replay_frames
