"""Hidden-hand error against time since the hand was last seen (hand tracking):

    python -m nemo_torch.forecast_curve --prepared test.safetensors --weights weights/nemo.pt weights/avatarposer.pt \
        --png weights/training/hidden-hand-error.png [--json OUT] [--every 2]
    python -m nemo_torch.forecast_curve --replot weights/metrics/hidden-hand-error.json \
        --png weights/training/hidden-hand-error.png

For every HT frame where a hand is hidden, the distance between the predicted and the true
wrist (what a user sees: the body's hand, which for HMD-NeMo comes through the mask tokens and
for AvatarPoser from zeros in the hand's inputs), binned by the time since that hand was last
tracked (0-5 s in 0.25 s bins; a hand not seen since its clip began counts from the clip's
first frame). Each bin is the mean over all hidden-hand frames that fall in it.
`--replot JSON` draws the curves a `--json` run saved (labels as they are in the file) without
recomputing them.
"""

import argparse
import json

import numpy as np
import torch

from .data import load_prepared
from .eval import clip_inputs
from .geometry import ForwardKinematics
from .inference import load_weights, predict_clips

BIN_S = 0.25
MAX_S = 5.0
WRISTS = (20, 21)
TITLE = "hidden hands under hand tracking"


def frames_since_seen(visible: np.ndarray) -> np.ndarray:
    """[T] bool -> [T] frames since the last visible frame (0 where visible)."""
    out = np.zeros(len(visible), dtype=np.int64)
    last = -1  # the clip's first frame counts as the last sighting of a hand never seen
    for t, v in enumerate(visible):
        if v:
            last = t
        out[t] = t - last if last >= 0 else t + 1
    return out


def curve(prepared, weights: str, every: int = 1) -> dict:
    data = load_prepared(prepared)
    name, model = load_weights(weights)
    fk = ForwardKinematics(data.offsets_m, data.parents)
    eyes = torch.tensor(json.loads(data.meta["eyes_from_head_joint_m"]), dtype=torch.float32)
    chosen = list(range(0, len(data.clips), every))
    preds = predict_clips(name, model, [clip_inputs(data, c, "ht") for c in chosen], fk, data.fps, eyes)
    bins = int(round(MAX_S / BIN_S))
    sums, counts = np.zeros(bins), np.zeros(bins, dtype=np.int64)
    t = data.tensors
    for c, (_, joints) in zip(chosen, preds):
        s = data.clip_slice(c)
        visible = t["visible_ht"][s].astype(bool)
        gt = t["joints_world_m"][s]
        for hand, wrist in enumerate(WRISTS):
            since = frames_since_seen(visible[:, hand]) / data.fps
            hidden = ~visible[:, hand] & (since < MAX_S)
            err = np.linalg.norm(joints.numpy()[:, wrist] - gt[:, wrist], axis=-1)
            b = np.minimum((since[hidden] / BIN_S).astype(np.int64), bins - 1)
            np.add.at(sums, b, err[hidden])
            np.add.at(counts, b, 1)
    with np.errstate(invalid="ignore"):
        mean_cm = np.where(counts > 0, sums / np.maximum(counts, 1) * 100.0, np.nan)
    return {"model": name, "weights": weights, "bin_s": BIN_S, "error_cm": mean_cm.tolist(), "frames": counts.tolist()}


def plot(curves: list[dict], png: str, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.6))
    for c in curves:
        x = (np.arange(len(c["error_cm"])) + 0.5) * c["bin_s"]
        ax.plot(x, c["error_cm"], "o-", ms=3, label=c.get("label", c["weights"]))
    ax.set_xlabel("time since the hand was last tracked [s]")
    ax.set_ylabel("hidden wrist position error [cm]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    # Below the axes: inside them the legend hid part of a curve wherever it went.
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--prepared")
    ap.add_argument("--weights", nargs="+")
    ap.add_argument("--replot", metavar="JSON", help="plot the curves of a saved --json file; nothing is recomputed")
    ap.add_argument("--labels", nargs="*", help="one legend label per weights file")
    ap.add_argument("--png", required=True)
    ap.add_argument("--json")
    ap.add_argument("--every", type=int, default=1, help="every k-th clip")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    if args.replot:
        with open(args.replot) as f:
            plot(json.load(f), args.png, TITLE)
        return
    if not args.prepared or not args.weights:
        ap.error("--prepared and --weights are required unless --replot is given")
    torch.set_num_threads(args.threads)
    curves = []
    for i, w in enumerate(args.weights):
        c = curve(args.prepared, w, args.every)
        c["label"] = args.labels[i] if args.labels and i < len(args.labels) else w
        curves.append(c)
        print(c["label"], " ".join(f"{e:.1f}" for e in c["error_cm"]))
    plot(curves, args.png, TITLE)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(curves, f, indent=2)


if __name__ == "__main__":
    main()
