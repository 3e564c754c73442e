"""The refinement's effect table (BENCHMARKS.md) from the `nemo eval --json` files that
`scripts/fit_effect.sh` writes, one per row, named as ROWS names them:

    python -m nemo_torch.fit_table runs/eval/fit-effect

Prints the Markdown table; a row whose file is missing is an error naming it.
"""

import argparse
import json
from pathlib import Path

# (file stem, the row's label in the table), in the table's order.
ROWS = [
    ("mc-none", "MC, none"),
    ("mc-session", "MC, none + smoothing (session)"),
    ("mc-l2", "MC, L2"),
    ("mc-robust", "MC, robust"),
    ("ht-none", "HT, none"),
    ("ht-easing", "HT, none + easing"),
    ("ht-session", "HT, none + smoothing and easing (session)"),
    ("ht-l2", "HT, L2"),
    ("ht-robust", "HT, robust"),
    ("ht-auto", "HT, auto"),
]

HEADER = (
    "| scenario, fit | head&hands MPJPE | MPJPE | upper | lower | MPJVE | jitter | re-entry jump | window "
    "| settled hand | MPJRE |\n|---|---|---|---|---|---|---|---|---|---|---|"
)


def _jump(m: dict, key: str) -> str:
    """A jump with its ground truth's in brackets; MC has no re-entries."""
    if m.get(key) is None:
        return "—"
    return f"{m[key]:.2f} ({m[key.replace('_cm', '_gt_cm')]:.2f})"


def row(label: str, m: dict) -> str:
    settled = m.get("tracked_hand_settled_cm")
    cells = [
        label,
        f"{m['hh_mpjpe_cm']:.2f}",
        f"{m['mpjpe_cm']:.4f}",
        f"{m['upper_mpjpe_cm']:.2f}",
        f"{m['lower_mpjpe_cm']:.2f}",
        f"{m['mpjve_cm_s']:.2f}",
        f"{m['jitter_1e2_m_s3']:.2f}",
        _jump(m, "reentry_jump_cm"),
        _jump(m, "reentry_window_jump_cm"),
        "—" if settled is None else f"{settled:.2f}",
        f"{m['mpjre_deg']:.2f}",
    ]
    return "| " + " | ".join(cells) + " |"


def table(folder: Path) -> str:
    lines = [HEADER]
    for stem, label in ROWS:
        path = folder / f"{stem}.json"
        if not path.is_file():
            raise SystemExit(f"{path}: missing (scripts/fit_effect.sh writes it)")
        try:
            m = json.loads(path.read_text())
            lines.append(row(label, m))
        except (json.JSONDecodeError, KeyError) as e:
            raise SystemExit(f"{path}: not a `nemo eval --json` file ({type(e).__name__}: {e})") from e
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    print(table(ap.parse_args(argv).folder))


if __name__ == "__main__":
    main()
