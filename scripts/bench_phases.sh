#!/usr/bin/env bash
# One avatar's frame phase by phase (`nemo bench --phases`) on 1 and 2 threads, f32 and bf16
# weights, each phase beside its own products' floor: docs/images/frame-phases.png and
# runs/bench/phases-*.json. Run it on a quiet machine (BENCHMARKS.md, "A frame phase by phase").
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/bench_prelude.sh
cases=("1 f32" "1 bf16" "2 f32" "2 bf16")
for c in "${cases[@]}"; do
  read -r threads precision <<<"$c"
  flag=(); [[ $precision == bf16 ]] && flag=(--bf16)
  ./target/release/nemo bench --weights "$weights" --threads "$threads" "${flag[@]}" --phases \
    --json "$out/phases-$threads-$precision.json" > /dev/null
  echo "$threads thread(s), $precision: done"
done
.venv/bin/python - "$out" <<'PY'
import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
d = sys.argv[1]
cases = [("1", "f32"), ("1", "bf16"), ("2", "f32"), ("2", "bf16")]
runs = [json.load(open(f"{d}/phases-{t}-{p}.json")) for t, p in cases]
names = [p["phase"] for p in runs[0]["phases"]]
fig, axes = plt.subplots(1, 4, figsize=(13, 4.6), sharey=True)
for ax, (t, p), run in zip(axes, cases, runs):
    us = [x["us_median"] for x in run["phases"]]
    floor = [x["floor_us"] for x in run["phases"]]
    y = range(len(names))
    ax.barh([i + 0.2 for i in y], us, height=0.4, label="measured", color="#3b7dd8")
    ax.barh([i - 0.2 for i in y], floor, height=0.4, label="its products' floor", color="#bbbbbb")
    ax.set_title(f"{t} thread{'s' if t != '1' else ''}, {p}: step {run['step_us_median']:.0f} µs\n"
                 f"(floor {run['floor_us']:.0f}, in sequence {run['sequential_floor_us']:.0f})", fontsize=9)
    ax.set_xlabel("µs per frame")
    ax.grid(axis="x", alpha=0.3)
axes[0].set_yticks(range(len(names)), names)
axes[0].invert_yaxis()
axes[0].legend(loc="lower right", fontsize=8)
cpu = runs[0]["cpu"]
fig.suptitle(f"One avatar's frame by phase, nemo bench --phases ({cpu['model']}, {cpu['kernels']} kernels, L2 {cpu['l2_bytes'] >> 10} KiB, L3 {cpu['l3_bytes'] >> 20} MiB)", fontsize=10)
fig.tight_layout()
fig.savefig("docs/images/frame-phases.png", dpi=110)
print("docs/images/frame-phases.png")
PY
