"""Per-joint rotation error of a model on a prepared split — what found the flipped joints of
the first HMD-NeMo run (DESIGN.md, "Decoder initialisation"):

    python -m nemo_torch.per_joint --prepared test.safetensors --weights weights/nemo.pt [--scenario mc] [--every 6]

Prints, per NeMo-22 joint, the mean absolute axis-angle component error (the MPJRE term, °)
and the mean geodesic angle (°) of its local rotation, over every `--every`-th clip.
"""

import argparse
import json
import math

import numpy as np
import torch

from .data import load_prepared
from .geometry import ForwardKinematics, rot6d_to_matrix
from .eval import clip_inputs
from .inference import axis_angle, load_weights, predict_clips

JOINTS = ["pelvis", "l_hip", "r_hip", "spine1", "l_knee", "r_knee", "spine2", "l_ankle", "r_ankle", "spine3", "l_foot", "r_foot",
          "neck", "l_collar", "r_collar", "head", "l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--prepared", required=True)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--scenario", choices=["mc", "ht"], default="mc")
    ap.add_argument("--every", type=int, default=6, help="use every n-th clip")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    data = load_prepared(args.prepared)
    t = data.tensors
    fk = ForwardKinematics(data.offsets_m, data.parents)
    eyes = torch.tensor(json.loads(data.meta["eyes_from_head_joint_m"]), dtype=torch.float32)
    idx = list(range(0, len(data.clips), args.every))
    clips = [clip_inputs(data, c, args.scenario) for c in idx]
    name, model = load_weights(args.weights)
    preds = predict_clips(name, model, clips, fk, data.fps, eyes)
    aa, geo = [], []
    for c, (local, _) in zip(idx, preds):
        gt = rot6d_to_matrix(torch.from_numpy(t["local_rot6d"][data.clip_slice(c)]))
        d = axis_angle(local) - axis_angle(gt)
        d = (d + math.pi) % (2 * math.pi) - math.pi
        aa.append(np.degrees(np.abs(d)).mean(axis=(0, 2)))
        rel = local.transpose(-1, -2) @ gt
        cos = ((rel.diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2).clamp(-1, 1)
        geo.append(np.degrees(torch.acos(cos).numpy()).mean(0))
    aa, geo = np.mean(aa, 0), np.mean(geo, 0)
    print(f"{args.weights} ({name}, {args.scenario.upper()}), {len(idx)} clips")
    print("| joint | axis-angle error ° | geodesic ° |\n|---|---|---|")
    for j, n in enumerate(JOINTS):
        print(f"| {j} {n} | {aa[j]:.1f} | {geo[j]:.1f} |")
    print(f"| MPJRE (joints 1-21) | {aa[1:].mean():.2f} | {geo[1:].mean():.2f} |")


if __name__ == "__main__":
    main()
