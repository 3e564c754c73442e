"""Time training steps (forward + backward + Adam) with and without `torch.compile`:

    python -m nemo_torch.step_time --prepared train.safetensors [--mc 256] [--ht 0] [--iters 4]

Prints the seconds of each iteration: the first compiled one includes the compilation.
Recorded in BENCHMARKS.md ("Training step").
"""

import argparse
import time

import torch

from .data import WindowSampler, load_prepared, validation_clips
from .geometry import ForwardKinematics
from .model import HmdNemo
from .train import step_loss


def run(model, sampler, fk, fps, mc: int, ht: int, iters: int) -> list[float]:
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    times = []
    for _ in range(iters):
        batch = sampler.batch(mc + ht, ht / max(1, mc + ht))
        t = time.perf_counter()
        loss, _ = step_loss("nemo", model, batch, fk, fps, True, "cpu")
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t)
    return times


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--prepared", required=True)
    ap.add_argument("--mc", type=int, default=256)
    ap.add_argument("--ht", type=int, default=0)
    ap.add_argument("--iters", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    data = load_prepared(args.prepared)
    train, _ = validation_clips(data)
    sampler = WindowSampler(data, train, seed=0)
    fk = ForwardKinematics(data.offsets_m, data.parents)
    eager = run(HmdNemo(), sampler, fk, data.fps, args.mc, args.ht, args.iters)
    print(f"eager, bf16 autocast, {args.mc} MC + {args.ht} HT windows: " + ", ".join(f"{t:.2f}" for t in eager) + " s")
    compiled = torch.compile(HmdNemo())
    times = run(compiled, sampler, fk, data.fps, args.mc, args.ht, args.iters)
    print(f"torch.compile, bf16 autocast, {args.mc} MC + {args.ht} HT windows: " + ", ".join(f"{t:.2f}" for t in times) + " s (first includes compiling)")


if __name__ == "__main__":
    main()
