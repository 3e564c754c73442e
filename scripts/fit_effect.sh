#!/usr/bin/env bash
# The refinement's effect on the test split (BENCHMARKS.md, "The refinement's effect on the test
# split"): `nemo eval` of WEIGHTS under MC and HT in every row of that table (the network alone,
# the session's body, each fit mode), one JSON per row under OUT, then the table in Markdown and
# the settling curve (docs/fit.md) drawn from the HT rows. About 1-2 min a row on one thread.
# Usage: scripts/fit_effect.sh [--weights weights/nemo.pt] [--out runs/eval/fit-effect] [--threads 1] [--split test]
#        [--title NAME]   (the weights' name on the curve, e.g. nemo-v8; the file's name by default)
set -euo pipefail
cd "$(dirname "$0")/.."
weights=weights/nemo.pt out=runs/eval/fit-effect threads=1 split=test title=
while (($#)); do
  case $1 in
    --weights) weights=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --split) split=$2; shift 2 ;;
    --title) title=$2; shift 2 ;;
    *) echo "fit_effect.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[[ -x target/release/nemo ]] || cargo build --release --quiet -p nemo-cli
mkdir -p "$out"
# name | scenario | flags: the rows in the table's order (nemo_torch.fit_table reads the names)
rows=(
  "mc-none|mc|--fit none --smoothing 0"
  "mc-session|mc|--fit none"
  "mc-l2|mc|--fit l2"
  "mc-robust|mc|--fit robust"
  "ht-none|ht|--fit none --smoothing 0 --reentry-easing 0"
  "ht-easing|ht|--fit none --smoothing 0"
  "ht-session|ht|--fit none"
  "ht-l2|ht|--fit l2"
  "ht-robust|ht|--fit robust"
  "ht-auto|ht|--fit auto"
)
for row in "${rows[@]}"; do
  IFS='|' read -r name scenario flags <<<"$row"
  [[ -f $out/$name.json ]] && { echo "== $name: $out/$name.json is there, kept =="; continue; }
  echo "== $name: nemo eval --scenario $scenario $flags =="
  # shellcheck disable=SC2086 # flags is a list of words
  ./target/release/nemo eval --weights "$weights" --data .cache/motion --split "$split" --scenario "$scenario" \
    $flags --threads "$threads" --json "$out/$name.json.part" >"$out/$name.log"
  mv "$out/$name.json.part" "$out/$name.json"
done
export PYTHONPATH=python
.venv/bin/python -m nemo_torch.fit_table "$out"
clips=$(.venv/bin/python -c 'import json, sys; print(json.load(open(sys.argv[1]))["clips"])' "$out/ht-auto.json")
.venv/bin/python -m nemo_torch.settling_curve --out "$out/settling-curve.png" \
  --title "HT, $split split ($clips clips), ${title:-$(basename "$weights")}" \
  "none (the session: smoothing, easing)=$out/ht-session.json" "l2=$out/ht-l2.json" \
  "robust (the paper's)=$out/ht-robust.json" "auto (settling)=$out/ht-auto.json"
echo "settling curve: $out/settling-curve.png (docs/images/settling-curve.png when released)"
