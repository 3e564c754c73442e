#!/usr/bin/env bash
# Rust against PyTorch eager, TorchScript and ONNX Runtime on the same checkpoint, machine and
# thread counts, one right after the other; prints medians and ratios and writes every JSON
# under runs/bench/. Run it on a quiet machine (nothing else on the cores).
# Usage: scripts/bench.sh [WEIGHTS]   (default weights/nemo.pt)
set -euo pipefail
cd "$(dirname "$0")/.."
weights=${1:-weights/nemo.pt}
out=runs/bench
mkdir -p "$out"
[[ -x target/release/nemo ]] || cargo build --release -p nemo-cli
[[ -x .venv/bin/python ]] || bash scripts/setup.sh
.venv/bin/python -c "import onnxruntime" 2>/dev/null || .venv/bin/pip install -q -e "python[bench]"
export PYTHONPATH=python
for threads in 1 2; do
  ./target/release/nemo bench --weights "$weights" --threads "$threads" --frames 3000 --json "$out/rust-t$threads.json" > /dev/null
  ./target/release/nemo bench --weights "$weights" --threads "$threads" --frames 3000 --bf16 --json "$out/rust-bf16-t$threads.json" > /dev/null
  .venv/bin/python -m nemo_torch.bench --weights "$weights" --threads "$threads" --frames 1000 --json "$out/torch-t$threads.json" > /dev/null
done
./target/release/nemo bench --weights "$weights" --threads 2 --batch 64 --frames 200 --json "$out/rust-b64-t2.json" > /dev/null
.venv/bin/python -m nemo_torch.bench --weights "$weights" --threads 2 --batch 64 --frames 200 --json "$out/torch-b64-t2.json" > /dev/null
.venv/bin/python - "$out" <<'PY'
import json, sys
d = sys.argv[1]
load = lambda n: json.load(open(f"{d}/{n}.json"))
print(f"{'case':34s} {'Rust µs':>9s} {'floor µs':>9s} {'Rust/floor':>10s} {'eager/Rust':>10s} {'TS/Rust':>8s} {'ORT/Rust':>8s}")
for t in (1, 2):
    torch = load(f"torch-t{t}")
    for tag, name in ((f"rust-t{t}", f"1 avatar, {t} thread(s), f32"), (f"rust-bf16-t{t}", f"1 avatar, {t} thread(s), bf16 wts")):
        r = load(tag)
        s = r["step_us_median"]
        print(f"{name:34s} {s:9.1f} {r['floor_us']:9.1f} {s / r['floor_us']:10.2f} {torch['torch_eager_us_median'] / s:10.2f} "
              f"{torch['torchscript_us_median'] / s:8.2f} {torch['onnxruntime_us_median'] / s:8.2f}")
r, torch = load("rust-b64-t2"), load("torch-b64-t2")
s = r["step_us_median"]
print(f"{'64 avatars, 2 threads, f32':34s} {s:9.1f} {'':>9s} {'':>10s} {torch['torch_eager_us_median'] / s:10.2f} "
      f"{torch['torchscript_us_median'] / s:8.2f} {torch['onnxruntime_us_median'] / s:8.2f}")
print(f"throughput, 64 avatars on 2 threads: Rust {64e6 / s:.0f}, eager {64e6 / torch['torch_eager_us_median']:.0f}, "
      f"TorchScript {64e6 / torch['torchscript_us_median']:.0f}, ORT {64e6 / torch['onnxruntime_us_median']:.0f} avatar-frames/s")
PY
