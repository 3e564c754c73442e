#!/usr/bin/env bash
# Sets up everything once on a fresh machine: the data cache, the Python environment, the
# release build. Idempotent; later calls return quickly.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${NEMO_SHARED:-../shared}
bash "$shared/data/unpack.sh" .cache
if [[ ! -x .venv/bin/python ]] || ! .venv/bin/python -c "import torch, safetensors, numpy, tqdm, matplotlib, pytest" 2>/dev/null; then
  python3 -m venv .venv
  .venv/bin/pip install --quiet --disable-pip-version-check -e "python[test]"
fi
cargo build --release --quiet -p nemo-cli
