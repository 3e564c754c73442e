"""Do the two evaluations of the network alone agree? A release measures HMD-NeMo on the test
split twice, in Python (`nemo_torch.eval --json`, the model card's numbers) and in Rust
(`nemo eval --fit none --smoothing 0 --reentry-easing 0 --json`, the fit-effect table's "none"
rows); each is the other's check, so a release fails when they part:

    python -m nemo_torch.metrics_agree weights/metrics/nemo-ht.json runs/eval/nemo-v11-fit-effect/ht-none.json

Compares every key of `metrics.KEYS` and the frame and clip counts; a key that differs by more
than `REL_TOL` of its size (or is missing) is an error naming the key, both files and both values.
"""

import argparse
import json
import math
from pathlib import Path

from .metrics import KEYS

# The two forward passes agree to 1e-5 per value (the golden fixtures), not to the bit, and the
# metrics are summed in different orders, so the means part by a few parts in a million
# (nemo-v11: 2e-6 at most, the MC jitter); a real divergence, such as one clip streamed
# differently, moves a mean by far more.
REL_TOL = 1e-4


def _load(path: Path) -> dict:
    try:
        metrics = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise SystemExit(f"{path}: {err}") from None
    if not isinstance(metrics, dict):
        raise SystemExit(f"{path}: not a metrics object (an evaluation's --json writes one)")
    return metrics


def disagreements(python: dict, rust: dict) -> list[str]:
    """One line per key on which the two evaluations part; empty when they agree."""
    out = []
    for key in ("frames", "clips"):
        if python.get(key) != rust.get(key):
            out.append(f"{key}: {python.get(key)} (Python) vs {rust.get(key)} (Rust)")
    for key in KEYS:
        a, b = python.get(key), rust.get(key)
        if not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
            out.append(f"{key}: {a!r} (Python) vs {b!r} (Rust), not both numbers")
        elif not math.isclose(a, b, rel_tol=REL_TOL, abs_tol=0.0):
            out.append(f"{key}: {a:.6f} (Python) vs {b:.6f} (Rust), {abs(a - b) / max(abs(a), abs(b)):.1e} apart")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("python_json", type=Path, help="nemo_torch.eval --json")
    parser.add_argument("rust_json", type=Path, help="nemo eval --fit none --smoothing 0 --reentry-easing 0 --json")
    args = parser.parse_args()
    bad = disagreements(_load(args.python_json), _load(args.rust_json))
    if bad:
        raise SystemExit(f"{args.python_json} and {args.rust_json} disagree:\n  " + "\n  ".join(bad))
    print(f"{args.python_json} and {args.rust_json} agree on {len(KEYS)} metrics (relative {REL_TOL:g})")


if __name__ == "__main__":
    main()
