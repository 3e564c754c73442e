#!/usr/bin/env bash
# Coverage-guided fuzzing (FUZZING.md): bash scripts/fuzz.sh TARGET SECONDS, TARGET one of
# checkpoint pickle safetensors bvh nemolog_line nemolog udp_stream session gltf_avatar, or all (each for SECONDS).
# Installs what it needs (a nightly toolchain, cargo-fuzz), seeds fuzz/corpus/TARGET from
# generated files, runs one libFuzzer process at nice 19 and appends its final statistics to
# fuzz/logs/TARGET.log. A crash or hang leaves its input in fuzz/artifacts/TARGET/.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: scripts/fuzz.sh TARGET SECONDS}
seconds=${2:?usage: scripts/fuzz.sh TARGET SECONDS}
all=(checkpoint pickle safetensors bvh nemolog_line nemolog udp_stream session gltf_avatar)
if [[ $target == all ]]; then
  for t in "${all[@]}"; do bash "$0" "$t" "$seconds"; done
  exit 0
fi
rustup toolchain list | grep -q '^nightly' || rustup toolchain install nightly --profile minimal
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
python=python3
[[ -x .venv/bin/python ]] && python=.venv/bin/python
"$python" fuzz/make_seeds.py
mkdir -p fuzz/logs
cd fuzz
# -rss_limit_mb: the bound every reader promises (a reader that allocates past it is a finding);
# -timeout: a hang is an input that takes over 10 s. -a keeps debug assertions and overflow checks
# on in the optimised build (cargo-fuzz turns them off with -O unless asked).
# NEMO_FUZZ_SANITIZER=none trades AddressSanitizer for more executions per second: the readers
# are safe Rust (bounds and overflow checks stay on); the SIMD kernels' unsafe code wants ASan.
nice -n 19 cargo +nightly fuzz run -O -a -s "${NEMO_FUZZ_SANITIZER:-address}" "$target" "corpus/$target" -- \
  -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
  2>&1 | tee "logs/$target.last" | grep -E '^#[0-9]+.*(INITED|DONE|pulse)|stat::|ERROR|panicked' || true
{ echo "== $(date -u +%FT%TZ) $target ${seconds}s sanitizer=${NEMO_FUZZ_SANITIZER:-address}"; grep -E 'INITED|DONE|stat::|ERROR|SUMMARY|panicked' "logs/$target.last" | tail -20; } >> "logs/$target.log"
