"""The tracked wrist's error against time since its hand came back into view (issue 21): one
curve per fit mode from `nemo eval --json` files (`tracked_hand_error_since_reentry_cm`, the
median over re-entries at each 60 Hz frame after the return).

    python -m nemo_torch.settling_curve --out docs/images/settling-curve.png \
        none=runs/eval/settle-final-ht-none.json l2=... robust=... auto=...
"""

import argparse
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="")
    ap.add_argument("curves", nargs="+", help="LABEL=eval.json")
    args = ap.parse_args(argv)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for item in args.curves:
        label, path = item.split("=", 1)
        d = json.load(open(path))
        curve = d["tracked_hand_error_since_reentry_cm"]
        t = [k / 60 for k, v in enumerate(curve) if v is not None]
        v = [v for v in curve if v is not None]
        settled = d.get("tracked_hand_settled_cm")
        ax.plot(t, v, label=f"{label} (settled {settled:.2f} cm, jump {d['reentry_jump_cm']:.1f} cm)")
    ax.axhline(1.0, color="k", lw=0.8, ls=":", label="1 cm")
    ax.axvline(0.25, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("time since the hand came back into view [s]")
    ax.set_ylabel("median wrist error on tracked frames [cm]")
    ax.set_yscale("log")
    ax.set_title(args.title, fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
