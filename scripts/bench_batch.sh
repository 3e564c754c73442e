#!/usr/bin/env bash
# Avatar-frames per second against batch size (1 to 256 avatars, 2 threads, f32), Rust and ONNX
# Runtime, with the FMA peak (the compute floor's throughput) drawn: docs/images/batch-throughput.png
# and runs/bench/batch.json. Run it on a quiet machine.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/bench_prelude.sh
bench_needs_onnx
for b in 1 2 4 8 16 32 64 128 256; do
  frames=$(( b >= 64 ? 100 : 400 ))
  ./target/release/nemo bench --weights "$weights" --threads 2 --batch "$b" --frames "$frames" --json "$out/batch-rust-$b.json" > /dev/null
  .venv/bin/python -m nemo_torch.bench --weights "$weights" --threads 2 --batch "$b" --frames $(( frames / 2 )) --json "$out/batch-torch-$b.json" > /dev/null
  echo "batch $b done"
done
.venv/bin/python - "$out" <<'PY'
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
d = sys.argv[1]
sizes = [1, 2, 4, 8, 16, 32, 64, 128, 256]
rust = [json.load(open(f"{d}/batch-rust-{b}.json")) for b in sizes]
torch = [json.load(open(f"{d}/batch-torch-{b}.json")) for b in sizes]
cpu = rust[0]["cpu"]
peak = [r["fma_peak_g_per_s"] * 1e9 / (r["multiply_adds_per_frame"] / b) for r, b in zip(rust, sizes)]
mem = [b * 1e6 / r["memory_floor_us"] for r, b in zip(rust, sizes)]
rf = [r["avatar_frames_per_s"] for r in rust]
ort = [b * 1e6 / t["onnxruntime_us_median"] for t, b in zip(torch, sizes)]
eager = [b * 1e6 / t["torch_eager_us_median"] for t, b in zip(torch, sizes)]
print(f"{'batch':>5s} {'Rust':>9s} {'ORT':>9s} {'eager':>9s} {'Rust/ORT':>8s} {'FMA peak':>9s} {'Rust/peak':>9s}")
for b, r, o, e, p in zip(sizes, rf, ort, eager, peak):
    print(f"{b:5d} {r:9.0f} {o:9.0f} {e:9.0f} {r / o:8.2f} {p:9.0f} {r / p:9.2f}")
json.dump({"sizes": sizes, "rust": rf, "onnxruntime": ort, "torch_eager": eager, "fma_peak": peak,
           "memory_floor": mem, "cpu": cpu}, open(f"{d}/batch.json", "w"), indent=2)
fig, ax = plt.subplots(figsize=(7, 4.2))
ax.plot(sizes, rf, "o-", label="nemo (Rust)")
ax.plot(sizes, ort, "s-", label="ONNX Runtime")
ax.plot(sizes, eager, "^-", label="PyTorch eager")
ax.plot(sizes, peak, "k--", label="FMA peak (compute floor)")
ax.plot(sizes, mem, "k:", label="memory floor (weights read once per step)")
ax.set_xscale("log", base=2); ax.set_yscale("log")
ax.set_xlabel("avatars stepped together"); ax.set_ylabel("avatar-frames / s (2 threads, f32)")
ax.set_title(f"{cpu['model']}, {cpu['kernels']}", fontsize=10)
ax.grid(True, which="both", alpha=0.3); ax.legend(fontsize=8)
fig.tight_layout(); fig.savefig("docs/images/batch-throughput.png", dpi=110)
print("wrote docs/images/batch-throughput.png")
PY
