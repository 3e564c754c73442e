# Sourced by the network's bench scripts (bench.sh, bench_batch.sh, bench_phases.sh) after their
# `cd` to the repository: the weights they time (their first argument; the shipped ones by
# default), where their JSON and figures go, the release CLI, and ONNX Runtime when asked for.
# Then `bench_needs_onnx` where ONNX Runtime is timed too.
weights=${1:-weights/nemo.pt}
out=runs/bench
mkdir -p "$out" docs/images
[[ -x target/release/nemo ]] || cargo build --release -p nemo-cli
bench_needs_onnx() {
  [[ -x .venv/bin/python ]] || bash scripts/setup.sh
  .venv/bin/python -c "import onnxruntime" 2>/dev/null || .venv/bin/pip install -q -e "python[bench]"
  export PYTHONPATH=python
}
