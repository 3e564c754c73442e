#!/usr/bin/env bash
# nemo-fit's L-BFGS against argmin (More–Thuente, Hager–Zhang), torch.optim.LBFGS and scipy's
# L-BFGS-B on the same problems to the same tolerance, in one run; prints a table of medians and
# ratios to nemo-fit. Usage: scripts/bench_fit.sh [rust repetitions] [python repetitions]
# Cases live in crates/nemo-fit/examples/bench_solvers.rs (Rust rows) and
# python/nemo_torch/bench_fit.py (Python rows), matched by case name.
set -euo pipefail
cd "$(dirname "$0")/.."
rust_repetitions="${1:-31}"
python_repetitions="${2:-7}"
rows="$(mktemp)"
trap 'rm -f "$rows"' EXIT
cargo run --release --quiet -p nemo-fit --example bench_solvers -- "$rust_repetitions" > "$rows"
# One thread everywhere (torch.set_num_threads(1) in the script; BLAS through the environment):
# threaded BLAS on this shared 2-core VM made scipy 7–20× slower and noisy.
OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 PYTHONPATH=python .venv/bin/python -m nemo_torch.bench_fit --rust "$rows" --repetitions "$python_repetitions"
