"""Golden fixtures for the Rust forward pass:

    python -m nemo_torch.golden --weights weights/nemo.pt --prepared .cache/train.safetensors --out tests/golden

Writes `tests/golden/nemo_ht_stream.safetensors`: the inputs of one HT stream (a CMU train
clip's features, both hands dropping out and coming back), and per frame every intermediate
(embedding, GRU input after mask-token substitution, hidden states, each encoder layer's
output, TAMT tokens and forecasts) and the final outputs, in float32, for its first 120
frames; `nemo_ht_long.safetensors`: the same stream's 1,200 frames, inputs and final outputs.
`tests/golden/checkpoints/`: tiny torch.save files the Rust reader must read or refuse.
And `tests/golden/layers.safetensors`: PyTorch's own `nn.Linear`, `nn.GRUCell`,
`nn.MultiheadAttention`, `nn.TransformerEncoderLayer` and `nn.LayerNorm` on random inputs,
weights included, for layer-by-layer tests. Both carry `format_version` in their metadata;
the Rust tests say to re-run this command when it changes.
"""

import argparse
import os

import torch
from safetensors.torch import save_file

from .data import load_prepared
from .inference import load_weights
from .model import HmdNemo, substitute_hidden

FORMAT_VERSION = "1"
STREAM_FRAMES = 120  # every intermediate, per frame
LONG_FRAMES = 1200  # inputs and final outputs only: the whole-log test


def stream_inputs(prepared: str, frames: int):
    """The first CMU clip of the prepared file with at least `frames` frames, MC features, and a
    visibility pattern in which each hand leaves and comes back (the clip's own HT visibility
    where it has gaps, forced gaps otherwise)."""
    d = load_prepared(prepared)
    for c, clip in enumerate(d.clips):
        s = d.clip_slice(c)
        if clip["source"] == "cmu" and s.stop - s.start >= frames:
            break
    else:
        raise SystemExit(f"{prepared}: no CMU clip of {frames} frames")
    feats = torch.from_numpy(d.tensors["features_mc"][s][:frames].copy())
    observed = torch.ones(frames, 2, dtype=torch.bool)
    observed[0, 1] = False  # right hand missing at t = 0: the learned initial token
    observed[30:75, 0] = False
    observed[50:120, 1] = False
    observed[160:163, 0] = False
    observed[200:400, 1] = False
    observed[500:900:7, 0] = False  # flickering at the edge of the view
    observed[1000:, :] = False  # both hands gone
    hidden = ~observed
    feats[:, [1, 3]] *= (~hidden[:, 0]).float()[:, None, None]
    feats[:, [2, 4]] *= (~hidden[:, 1]).float()[:, None, None]
    return clip["name"], feats, observed


@torch.no_grad()
def run_stream(model: HmdNemo, feats: torch.Tensor, observed: torch.Tensor) -> dict:
    out = {k: [] for k in ["embedding", "gru_input", "hidden", "tokens", "next_token", "forecast", "rot6d", "root_m"]}
    out.update({f"encoder_layer{l}": [] for l in range(len(model.encoder.layers))})
    h = pending = None
    weights = model.gru_weights()
    for t in range(len(feats)):
        emb = model.embed_all(feats[t][None])
        if h is None:
            h = model.initial_hidden(emb[:, 0])
            pending = torch.stack([m.initial_token for m in model.tamt])[None]
            out["initial_hidden"] = [h[:, 0].clone()]
        x = substitute_hidden(emb, observed[t][None], pending)
        h = model.gru_step(x.transpose(0, 1), h, weights)
        z = h.transpose(0, 1)
        for l, layer in enumerate(model.encoder.layers):
            z = layer(z)
            out[f"encoder_layer{l}"].append(z[0])
        pending, forecast = model.tamt_all(z)
        rot6d, root = model.decode(z)
        for k, v in [("embedding", emb[0]), ("gru_input", x[0]), ("hidden", h[:, 0]), ("tokens", z[0]), ("next_token", pending[0]),
                     ("forecast", forecast[0]), ("rot6d", rot6d[0]), ("root_m", root[0])]:
            out[k].append(v)
    return {k: torch.stack(v).contiguous() for k, v in out.items()}


@torch.no_grad()
def layer_fixtures(seed: int = 7) -> dict:
    g = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    t = {}
    lin = torch.nn.Linear(37, 19)
    x = torch.randn(5, 37, generator=g)
    t.update({"linear.weight": lin.weight, "linear.bias": lin.bias, "linear.input": x, "linear.output": lin(x)})
    cell = torch.nn.GRUCell(33, 24)
    x, h = torch.randn(3, 33, generator=g), torch.randn(3, 24, generator=g)
    t.update({f"gru.{k}": v for k, v in cell.state_dict().items()})
    t.update({"gru.input": x, "gru.hidden": h, "gru.output": cell(x, h)})
    mha = torch.nn.MultiheadAttention(64, 4, batch_first=True)
    x = torch.randn(2, 5, 64, generator=g)
    t.update({f"mha.{k}": v for k, v in mha.state_dict().items()})
    t.update({"mha.input": x, "mha.output": mha(x, x, x, need_weights=False)[0]})
    enc = torch.nn.TransformerEncoderLayer(64, 4, 128, dropout=0.0, batch_first=True).eval()
    t.update({f"encoder_layer.{k}": v for k, v in enc.state_dict().items()})
    t.update({"encoder_layer.input": x, "encoder_layer.output": enc(x)})
    norm = torch.nn.LayerNorm(64)
    torch.nn.init.normal_(norm.weight)
    torch.nn.init.normal_(norm.bias)
    x = torch.randn(4, 64, generator=g) * 3 + 1
    t.update({"layer_norm.weight": norm.weight, "layer_norm.bias": norm.bias, "layer_norm.input": x, "layer_norm.output": norm(x)})
    x = torch.linspace(-30, 30, 601)
    t.update({"act.input": x, "act.tanh": torch.tanh(x), "act.sigmoid": torch.sigmoid(x), "act.exp": torch.exp(x.clamp(max=20)),
              "act.leaky_relu": torch.nn.functional.leaky_relu(x, 0.01)})
    return {k: v.detach().clone().contiguous().float() for k, v in t.items()}


class _Exploit:
    """Pickles as a call of os.system: what a malicious checkpoint does. Never unpickled here."""

    def __reduce__(self):
        return (os.system, ("echo this checkpoint ran code",))


def checkpoint_fixtures(out: str):
    """Small torch.save files for the Rust checkpoint reader: valid (float32, bfloat16), and
    files it must refuse (a pickle that calls os.system; a whole pickled module)."""
    os.makedirs(out, exist_ok=True)
    torch.manual_seed(3)
    lin = torch.nn.Linear(3, 2)
    state = {k: v.detach().clone() for k, v in lin.state_dict().items()}
    torch.save(lin.state_dict(), os.path.join(out, "linear_state_dict.pt"))
    save_file(state, os.path.join(out, "linear_state_dict.safetensors"))
    torch.save({k: v.to(torch.bfloat16) for k, v in state.items()}, os.path.join(out, "linear_bf16.pt"))
    torch.save({"weight": state["weight"].t()}, os.path.join(out, "transposed.pt"))  # non-contiguous
    torch.save(lin, os.path.join(out, "whole_module.pt"))
    torch.save({"weight": state["weight"], "payload": _Exploit()}, os.path.join(out, "exploit.pt"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--weights", required=True)
    ap.add_argument("--prepared", required=True, help="prepared train split (the stream's inputs come from a CMU clip)")
    ap.add_argument("--out", default="tests/golden")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    name, model = load_weights(args.weights)
    if name != "nemo":
        raise SystemExit(f"{args.weights}: golden fixtures are for HMD-NeMo weights")
    clip, feats, observed = stream_inputs(args.prepared, LONG_FRAMES)
    full = run_stream(model, feats, observed)
    tensors = {"input.features": feats[:STREAM_FRAMES].clone(), "input.observed": observed[:STREAM_FRAMES].to(torch.uint8)}
    tensors.update({f"output.{k}": v[:STREAM_FRAMES].clone() for k, v in full.items()})
    long = {"input.features": feats, "input.observed": observed.to(torch.uint8)}
    long.update({f"output.{k}": full[k] for k in ["rot6d", "root_m", "forecast"]})
    os.makedirs(args.out, exist_ok=True)
    meta = {"format_version": FORMAT_VERSION, "weights": os.path.basename(args.weights), "clip": clip,
            "regenerate": "python -m nemo_torch.golden --weights weights/nemo.pt --prepared .cache/train.safetensors"}
    save_file(tensors, os.path.join(args.out, "nemo_ht_stream.safetensors"), metadata=meta)
    save_file(long, os.path.join(args.out, "nemo_ht_long.safetensors"), metadata=meta)
    save_file(layer_fixtures(), os.path.join(args.out, "layers.safetensors"), metadata=meta)
    checkpoint_fixtures(os.path.join(args.out, "checkpoints"))
    print(f"wrote {args.out}/: nemo_ht_stream ({STREAM_FRAMES} frames, every intermediate), nemo_ht_long ({len(feats)} frames) of {clip}; layers")


if __name__ == "__main__":
    main()
