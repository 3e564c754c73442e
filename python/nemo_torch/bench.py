"""Time one frame of HMD-NeMo in PyTorch eager, TorchScript and ONNX Runtime, on the same
weights and frames, at the same thread count, and print the medians and ratios:

    python -m nemo_torch.bench --weights weights/nemo.pt --threads 1 [--batch 1] [--json OUT]

The step is `StepModule`: features [B, 5, 18], observed [B, 2], hidden [5, B, 256], pending
[B, 2, 128] -> pose [B, 135], forecast [B, 2, 9], hidden', pending' — the Rust `Session::step`'s
work. `--json` writes {"torch_eager_us_median", "torchscript_us_median", "onnxruntime_us_median"}
(per step of the whole batch).
"""

import argparse
import json
import os
import statistics
import tempfile
import time

import torch

from .inference import load_weights
from .model import HmdNemo, substitute_hidden


class StepModule(torch.nn.Module):
    def __init__(self, model: HmdNemo):
        super().__init__()
        self.m = model

    def forward(self, features, observed, hidden, pending):
        m = self.m
        emb = m.embed_all(features)
        x = substitute_hidden(emb, observed, pending)
        h = m.gru_step(x.transpose(0, 1), hidden, m.gru_weights())
        tokens = m.encoder(h.transpose(0, 1))
        next_tokens, forecast = m.tamt_all(tokens)
        out = m.decoder(tokens.flatten(-2))
        return out, forecast, h, next_tokens


def time_it(fn, frames: int, warmup: int = 50) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(frames):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e6)
    return statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    name, model = load_weights(args.weights)
    if name != "nemo":
        raise SystemExit("bench times HMD-NeMo weights")
    step = StepModule(model).eval()
    b = args.batch
    g = torch.Generator().manual_seed(0)
    inputs = (torch.randn(b, 5, 18, generator=g), torch.rand(b, 2, generator=g) > 0.3, torch.randn(5, b, 256, generator=g).tanh(), torch.randn(b, 2, 128, generator=g))
    results = {}
    with torch.inference_mode():
        results["torch_eager_us_median"] = time_it(lambda: step(*inputs), args.frames)
    with torch.no_grad():
        scripted = torch.jit.freeze(torch.jit.trace(step, inputs).eval())
        results["torchscript_us_median"] = time_it(lambda: scripted(*inputs), args.frames)
    import onnxruntime as ort

    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "step.onnx")
        torch.onnx.export(step, inputs, path, input_names=["features", "observed", "hidden", "pending"], dynamo=False)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = args.threads
        opts.inter_op_num_threads = 1
        sess = ort.InferenceSession(path, opts, providers=["CPUExecutionProvider"])
        feeds = {k: v.numpy() for k, v in zip(["features", "observed", "hidden", "pending"], inputs)}
        results["onnxruntime_us_median"] = time_it(lambda: sess.run(None, feeds), args.frames)
    print(f"one step of {b} avatar(s), {args.threads} thread(s), median of {args.frames}:")
    for k, v in results.items():
        print(f"  {k:24s} {v:9.1f} µs   ({b / v * 1e6:8.0f} avatar-frames/s)")
    print(f"  ratios: eager / ORT = {results['torch_eager_us_median'] / results['onnxruntime_us_median']:.2f}, "
          f"TorchScript / ORT = {results['torchscript_us_median'] / results['onnxruntime_us_median']:.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()
