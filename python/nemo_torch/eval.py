"""Evaluate shipped weights on a prepared split:

    python -m nemo_torch.eval --prepared test.safetensors --weights weights/nemo.pt --scenario ht [--json OUT]
    python -m nemo_torch.eval --prepared train.safetensors --subset validation ...  # model selection

Prints the metrics as a Markdown table; --json writes one object with exactly the keys of
`metrics.KEYS` plus `frames` and `clips` (the Rust `nemo eval` writes the same).
"""

import argparse
import json

import numpy as np
import torch
from tqdm import tqdm

from .data import load_prepared, validation_clips
from .geometry import ForwardKinematics, rot6d_to_matrix
from .inference import axis_angle, load_weights, predict_clips
from .metrics import markdown_table, mean_over_sequences, sequence_metrics


def clip_inputs(data, c: int, scenario: str) -> dict:
    """Clip c of a prepared split as `predict_clips` takes it, under MC or HT."""
    t, s = data.tensors, data.clip_slice(c)
    obs = t["visible_ht"][s].astype(bool) if scenario == "ht" else np.ones((s.stop - s.start, 2), bool)
    return {"features": torch.from_numpy(t[f"features_{scenario}"][s]), "observed": torch.from_numpy(obs),
            "heading_yaw": torch.from_numpy(t["heading_yaw_rad"][s]), "heading_origin_m": torch.from_numpy(t["heading_origin_m"][s])}


def evaluate(prepared: str, weights: str, scenario: str, threads: int = 2, progress: bool = True,
             subset: str = "all") -> dict:
    """`subset="validation"`: only the clips training holds out (`data.validation_clips`), the
    ones to choose weights on; the Rust `nemo eval --subset validation` takes the same."""
    torch.set_num_threads(threads)
    data = load_prepared(prepared)
    chosen = validation_clips(data)[1] if subset == "validation" else list(range(len(data.clips)))
    name, model = load_weights(weights)
    t = data.tensors
    fk = ForwardKinematics(data.offsets_m, data.parents)
    eyes = torch.tensor(json.loads(data.meta["eyes_from_head_joint_m"]), dtype=torch.float32)
    clips = [clip_inputs(data, c, scenario) for c in chosen]
    preds = predict_clips(name, model, clips, fk, data.fps, eyes)
    per_seq = []
    for c, (local, joints) in zip(chosen, tqdm(preds, desc=f"metrics {scenario}", disable=not progress)):
        s = data.clip_slice(c)
        gt_local = rot6d_to_matrix(torch.from_numpy(t["local_rot6d"][s]))
        per_seq.append(sequence_metrics(axis_angle(local), axis_angle(gt_local), joints.numpy(), t["joints_world_m"][s], data.fps))
    return mean_over_sequences(per_seq, sum(len(c["features"]) for c in clips))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--prepared", required=True)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--scenario", choices=["mc", "ht"], required=True)
    ap.add_argument("--json", help="write the metrics here")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--subset", choices=["all", "validation"], default="all",
                    help="validation: the clips training holds out (choose weights on these, never on test)")
    args = ap.parse_args(argv)
    m = evaluate(args.prepared, args.weights, args.scenario, args.threads, subset=args.subset)
    print(markdown_table({f"{args.weights} ({args.scenario.upper()})": m}))
    print(f"\n{m['clips']} clips, {m['frames']} frames")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(m, f, indent=2)


if __name__ == "__main__":
    main()
