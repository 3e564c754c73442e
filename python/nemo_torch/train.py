"""Train HMD-NeMo or the AvatarPoser baseline on a prepared split.

    python -m nemo_torch.train --prepared train.safetensors --model nemo --out runs/nemo --steps 1600

Resumable: the run folder keeps `checkpoint.pt` (model, optimiser, step, sampler state) and
a re-run with the same --out continues from it; on a machine without the run folder,
`--init weights/nemo.pt` continues from the shipped weights (with a fresh optimiser). Writes `log.csv`, `curves.png`, `best.pt`
(the state_dict with the lowest validation loss) and `last.pt`.
"""

import argparse
import csv
import math
import os
import time

import numpy as np
import torch
from tqdm import tqdm

from .augment import Augment
from .avatarposer import WINDOW, AvatarPoser, avatarposer_input
from .data import WindowSampler, load_prepared, validation_clips
from .geometry import ForwardKinematics
from .losses import W_JERK, W_REENTRY, W_ROT, avatarposer_loss, nemo_loss
from .lanes import LaneSampler
from .model import CarriedState, HmdNemo

TERMS = ["rot", "root", "pos", "vel", "forecast", "jerk", "reentry"]
VAL_BATCH = 256
VAL_HT_FRACTION = 0.5
LOG_FIELDS = ["step", "elapsed_s", "lr", "loss", *TERMS, "val_loss"]


def build(model: str) -> torch.nn.Module:
    return {"nemo": HmdNemo, "avatarposer": AvatarPoser}[model]()


def to_device(batch: dict, device: str) -> dict:
    return {k: v.to(device) if torch.is_tensor(v) else v for k, v in batch.items()}


def step_loss(name, model, batch, fk, fps, bf16, device, w=None):
    w = w or {}
    with torch.autocast(device_type=device.split(":")[0], dtype=torch.bfloat16, enabled=bf16):
        if name == "nemo":
            n_ht = batch["n_ht"]
            carried = batch.get("state")  # a CarriedState with --carry-state (lanes.py)
            parts_out, states = [], []
            # HT windows need the recurrent path; MC windows take the batched one.
            for sl in (slice(0, n_ht), slice(n_ht, None)):
                sub = {k: (v[sl] if torch.is_tensor(v) else v) for k, v in batch.items()}
                if sub["features"].shape[0] == 0:
                    continue
                state = None if carried is None else CarriedState(carried.hidden[:, sl], carried.pending[sl], carried.fresh[sl])
                out = model(sub["features"], sub["observed"], state)
                states.append(out["state"])
                parts_out.append((nemo_loss(out, sub, fk, fps, **w), sub["features"].shape[0]))
            total_n = sum(n for _, n in parts_out)
            loss = sum(l * n for (l, _), n in parts_out) / total_n
            parts = {k: sum(p[k].detach() * n for (_, p), n in parts_out) / total_n for k in parts_out[0][0][1]}
            if carried is not None:
                parts["state"] = CarriedState(torch.cat([s.hidden for s in states], 1), torch.cat([s.pending for s in states], 0),
                                              torch.cat([s.fresh for s in states], 0)).detach()
            return loss, parts
        x = avatarposer_input(batch["features"], fps)
        rot6d = model(x)
        return avatarposer_loss(rot6d, batch, fk)


def lr_at(step: int, steps: int, lr: float) -> float:
    """Linear warm-up over 50 steps, then cosine decay to lr/100."""
    if step < 50:
        return lr * (step + 1) / 50
    t = min(1.0, (step - 50) / max(1, steps - 50))
    return lr * (0.01 + 0.99 * 0.5 * (1 + math.cos(math.pi * t)))


def drop_log_after(log_path: str, step: int):
    """Keep the log's rows up to the checkpoint's `step`: a run stopped between checkpoints
    logged steps it now trains again, and each step's row must appear once."""
    if not os.path.exists(log_path):
        return
    with open(log_path, newline="") as f:
        rows = list(csv.reader(f))
    kept = rows[:1] + [r for r in rows[1:] if r and int(r[0]) <= step]
    tmp = log_path + ".tmp"
    with open(tmp, "w", newline="") as f:
        csv.writer(f).writerows(kept)
    os.replace(tmp, log_path)


def plot(log_path: str, png_path: str, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(open(log_path)))
    if not rows:
        return
    steps = [int(r["step"]) for r in rows]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].plot(steps, [float(r["loss"]) for r in rows], label="train", alpha=0.6)
    val = [(int(r["step"]), float(r["val_loss"])) for r in rows if r["val_loss"]]
    if val:
        axes[0].plot(*zip(*val), "o-", label="validation")
    axes[0].set_yscale("log")
    axes[0].set_xlabel("step (batch 256 x 40 frames)")
    axes[0].set_ylabel("loss")
    axes[0].legend()
    axes[0].set_title(title)
    for k in TERMS:
        vals = [float(r[k]) for r in rows if r.get(k)]
        if vals and any(vals):
            axes[1].plot(steps[: len(vals)], vals, label=k, alpha=0.7)
    axes[1].set_yscale("log")
    axes[1].set_xlabel("step")
    axes[1].set_title("loss terms (train)")
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(png_path, dpi=90)
    plt.close(fig)


@torch.no_grad()
def validate(name, model, val_batches, fk, fps, bf16, device, w=None) -> float:
    model.eval()
    total = 0.0
    for b in val_batches:
        loss, _ = step_loss(name, model, to_device(b, device), fk, fps, bf16, device, w)
        total += float(loss)
    model.train()
    return total / len(val_batches)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--prepared", required=True, help="prepared train split (nemo prepare)")
    ap.add_argument("--model", choices=["nemo", "avatarposer"], default="nemo")
    ap.add_argument("--out", required=True, help="run folder (resumed if it holds a checkpoint)")
    ap.add_argument("--steps", type=int, default=1600)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--window", type=int, default=40,
                    help="HMD-NeMo: frames per training window (validation windows stay 40, so the loss curve stays comparable; "
                         "AvatarPoser's input window is fixed at 40)")
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--ht-fraction", type=float, default=0.5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--bf16", choices=["auto", "on", "off"], default="auto", help="bf16 autocast (auto: on)")
    ap.add_argument("--val-every", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mirror", type=float, default=0.0, help="probability of mirroring a training window left-right (augment.py)")
    ap.add_argument("--hand-dropout", type=float, default=0.0, help="probability of a new random visibility pattern per hand of an HT window (augment.py)")
    ap.add_argument("--rot-weight", type=float, default=W_ROT,
                    help=f"HMD-NeMo's weight on the L1 of local rotations (6D) in its loss (losses.py; default {W_ROT})")
    ap.add_argument("--jerk-weight", type=float, default=W_JERK,
                    help="HMD-NeMo: weight on the L1 between the prediction's and the truth's jerk, in 10^2 m/s^3 (losses.py; default off)")
    ap.add_argument("--reentry-weight", type=float, default=W_REENTRY,
                    help="HMD-NeMo: weight on the joint-velocity L1 on the frames a hand comes back (losses.py; default off)")
    ap.add_argument("--carry-state", action="store_true",
                    help="HMD-NeMo: each of the batch's windows continues its lane's last one, from the state the network left "
                         "it in (lanes.py); validation windows stay fresh")
    ap.add_argument("--carry-pool", type=int, default=1,
                    help="with --carry-state: keep this many times --batch lanes and draw each step's from them at random, "
                         "so consecutive batches share few clips (lanes.py; default 1: every lane every step)")
    ap.add_argument("--init", help="start from these weights (a state_dict, e.g. weights/nemo.pt) when the run folder has no checkpoint")
    args = ap.parse_args(argv)

    weights = {"w_rot": args.rot_weight, "w_jerk": args.jerk_weight, "w_reentry": args.reentry_weight}
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    bf16 = args.bf16 != "off"
    os.makedirs(args.out, exist_ok=True)
    data = load_prepared(args.prepared)
    train_clips, val_clips = validation_clips(data)
    if args.model == "avatarposer" and args.window != WINDOW:
        ap.error(f"--window: AvatarPoser's input window is {WINDOW} frames")
    if args.carry_state and args.model != "nemo":
        ap.error("--carry-state: HMD-NeMo only (AvatarPoser has no state to carry)")
    if args.carry_pool < 1 or (args.carry_pool > 1 and not args.carry_state):
        ap.error("--carry-pool: a whole number >= 1, with --carry-state")
    if args.carry_state:
        sampler = LaneSampler(data, train_clips, args.batch, args.ht_fraction, length=args.window, seed=args.seed,
                              mirror_probability=args.mirror, hand_dropout=args.hand_dropout, pool=args.carry_pool * args.batch)
    else:
        sampler = WindowSampler(data, train_clips, length=args.window, seed=args.seed)
    val_sampler = WindowSampler(data, val_clips, seed=12345)
    # Fixed validation windows (2 x 256 of 40 frames, half of them HT) whatever --batch,
    # --window and --ht-fraction, so every run's validation loss is measured on the same windows.
    val_batches = [val_sampler.batch(VAL_BATCH, VAL_HT_FRACTION) for _ in range(2)]
    fk = ForwardKinematics(data.offsets_m, data.parents).to(args.device)
    model = build(args.model).to(args.device)
    opt = torch.optim.Adam(model.parameters(), lr=args.lr)

    ckpt_path = os.path.join(args.out, "checkpoint.pt")
    log_path = os.path.join(args.out, "log.csv")
    step, elapsed, best = 0, 0.0, float("inf")
    if os.path.exists(ckpt_path):
        ck = torch.load(ckpt_path, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        step, elapsed, best = ck["step"], ck["elapsed_s"], ck["best_val"]
        if args.carry_state:
            sampler.load_state_dict(ck["lanes"])
        else:
            sampler.rng.bit_generator.state = ck["sampler_rng"]
        torch.set_rng_state(ck["torch_rng"])
        drop_log_after(log_path, step)
        print(f"resumed {args.out} at step {step}")
    else:
        if args.init:
            model.load_state_dict(torch.load(args.init, map_location=args.device, weights_only=True))
            print(f"initialised from {args.init}")
        with open(log_path, "w", newline="") as f:
            csv.writer(f).writerow(LOG_FIELDS)
    n_params = sum(p.numel() for p in model.parameters())
    print(f"{args.model}: {n_params} parameters; {len(train_clips)} train clips, {len(val_clips)} validation clips; bf16={bf16}")

    # Carried lanes augment their own windows (lanes.py): mirrored for a whole clip.
    wants_augment = not args.carry_state and (args.mirror > 0 or args.hand_dropout > 0)
    augment = Augment(args.mirror, args.hand_dropout) if wants_augment else None
    bar = tqdm(total=args.steps, initial=step, desc=args.model, dynamic_ncols=True)
    model.train()
    while step < args.steps:
        t0 = time.time()
        lr = lr_at(step, args.steps, args.lr)
        for g in opt.param_groups:
            g["lr"] = lr
        batch = to_device(sampler.batch() if args.carry_state else sampler.batch(args.batch, args.ht_fraction, augment), args.device)
        loss, parts = step_loss(args.model, model, batch, fk, data.fps, bf16, args.device, weights)
        if args.carry_state:
            sampler.carry(parts.pop("state"))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        step += 1
        elapsed += time.time() - t0
        val_loss = ""
        if step % args.val_every == 0 or step == args.steps:
            val_loss = validate(args.model, model, val_batches, fk, data.fps, bf16, args.device, weights)
            if val_loss < best:
                best = val_loss
                torch.save(model.state_dict(), os.path.join(args.out, "best.pt"))
            torch.save(model.state_dict(), os.path.join(args.out, "last.pt"))
            tmp = ckpt_path + ".tmp"
            torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step, "elapsed_s": elapsed, "best_val": best,
                        "sampler_rng": sampler.rng.bit_generator.state,
                        "lanes": sampler.state_dict() if args.carry_state else None, "torch_rng": torch.get_rng_state(), "args": vars(args)}, tmp)
            os.replace(tmp, ckpt_path)
        with open(log_path, "a", newline="") as f:
            # Detached: float() of a tensor that needs a gradient warns on every step.
            csv.writer(f).writerow([step, f"{elapsed:.1f}", f"{lr:.2e}", f"{float(loss.detach()):.5f}"]
                                   + [f"{float(torch.as_tensor(parts[k]).detach()):.5f}" if k in parts else "" for k in TERMS]
                                   + [f"{val_loss:.5f}" if val_loss != "" else ""])
        if val_loss != "":
            plot(log_path, os.path.join(args.out, "curves.png"), f"{args.model} training")
        bar.set_postfix(loss=f"{float(loss.detach()):.4f}", val=f"{best:.4f}", s_per_step=f"{time.time() - t0:.2f}")
        bar.update(1)
    bar.close()
    print(f"done: {step} steps, {elapsed / 60:.1f} min, best validation loss {best:.5f}")


if __name__ == "__main__":
    main()
