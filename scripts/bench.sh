#!/usr/bin/env bash
# Rust against PyTorch eager, TorchScript and ONNX Runtime on the same checkpoint, machine and
# thread counts, one right after the other; prints the step against its roofline (nemo bench:
# the larger of the memory floor and the compute floor; "in seq." is each product at its own
# bound, one after another), medians and ratios, and writes every
# JSON under runs/bench/. Run it on a quiet machine (nothing else on the cores).
# Usage: scripts/bench.sh [WEIGHTS]   (default weights/nemo.pt)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/bench_prelude.sh
bench_needs_onnx
nemo() { ./target/release/nemo bench --weights "$weights" "$@" > /dev/null; }
for threads in 1 2; do
  nemo --threads "$threads" --frames 3000 --json "$out/rust-t$threads.json"
  nemo --threads "$threads" --frames 3000 --bf16 --json "$out/rust-bf16-t$threads.json"
  nemo --threads "$threads" --frames 500 --cold --json "$out/rust-cold-t$threads.json"
  nemo --threads "$threads" --frames 500 --cold --bf16 --json "$out/rust-cold-bf16-t$threads.json"
  .venv/bin/python -m nemo_torch.bench --weights "$weights" --threads "$threads" --frames 1000 --json "$out/torch-t$threads.json" > /dev/null
done
nemo --threads 2 --batch 64 --frames 200 --json "$out/rust-b64-t2.json"
.venv/bin/python -m nemo_torch.bench --weights "$weights" --threads 2 --batch 64 --frames 200 --json "$out/torch-b64-t2.json" > /dev/null
.venv/bin/python - "$out" <<'PY'
import json, sys
d = sys.argv[1]
load = lambda n: json.load(open(f"{d}/{n}.json"))
cpu = load("rust-t1")["cpu"]
mib = lambda b: f"{b / 2**20:g} MiB" if b and b >= 2**20 else (f"{b / 2**10:g} KiB" if b else "?")
print(f"machine: {cpu['model']} ({cpu['arch']}, {cpu['kernels']} kernels; L1d {mib(cpu['l1d_bytes'])}, "
      f"L2 {mib(cpu['l2_bytes'])}, L3 {mib(cpu['l3_bytes'])} per instance)")
r = load("rust-t1")
print(f"a frame: {r['flops_per_frame'] / 1e6:.2f} MFLOP ({r['multiply_adds_per_frame'] / 1e6:.2f} M multiply-adds), "
      f"{r['weight_bytes'] / 1e6:.1f} MB of f32 weights")
head = (f"{'case':38s} {'Rust µs':>9s} {'memory':>8s} {'compute':>8s} {'floor':>8s} {'bound':>8s} {'Rust/floor':>10s} "
        f"{'in seq.':>8s} {'Rust/seq':>8s} {'eager/Rust':>10s} {'TS/Rust':>8s} {'ORT/Rust':>8s}")
print(head)
def row(name, r, torch=None):
    s, mem = r["step_us_median"], (r["dram_floor_us"] if r["cold"] else r["memory_floor_us"])
    ratios = (f"{torch['torch_eager_us_median'] / s:10.2f} {torch['torchscript_us_median'] / s:8.2f} "
              f"{torch['onnxruntime_us_median'] / s:8.2f}") if torch else ""
    seq = r["sequential_floor_us"]
    print(f"{name:38s} {s:9.1f} {mem:8.1f} {r['compute_floor_us']:8.1f} {r['floor_us']:8.1f} {r['bound']:>8s} "
          f"{s / r['floor_us']:10.2f} {seq:8.1f} {s / seq:8.2f} {ratios}")
for t in (1, 2):
    torch = load(f"torch-t{t}")
    row(f"1 avatar, {t} thread(s), f32", load(f"rust-t{t}"), torch)
    row(f"1 avatar, {t} thread(s), bf16 wts", load(f"rust-bf16-t{t}"), torch)
    row(f"1 avatar, {t} thread(s), f32, cold", load(f"rust-cold-t{t}"))
    row(f"1 avatar, {t} thread(s), bf16 wts, cold", load(f"rust-cold-bf16-t{t}"))
r, torch = load("rust-b64-t2"), load("torch-b64-t2")
row("64 avatars, 2 threads, f32", r, torch)
s = r["step_us_median"]
print(f"throughput, 64 avatars on 2 threads: Rust {64e6 / s:.0f}, eager {64e6 / torch['torch_eager_us_median']:.0f}, "
      f"TorchScript {64e6 / torch['torchscript_us_median']:.0f}, ORT {64e6 / torch['onnxruntime_us_median']:.0f} avatar-frames/s")
PY
