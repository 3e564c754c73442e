"""Export trained state_dicts as the shipped weights:

    python -m nemo_torch.export --nemo runs/nemo/best.pt --avatarposer runs/avatarposer/best.pt --out weights

writes `nemo.pt` (`torch.save(model.state_dict())`, as PyTorch users write it), `nemo.safetensors`
(the same names) and `avatarposer.pt`, after loading each into its model (so a name or shape
that does not fit fails here, not in a user's hands).
"""

import argparse
import os

import torch
from safetensors.torch import save_file

from .avatarposer import AvatarPoser
from .model import HmdNemo


def checked_state(path: str, model: torch.nn.Module) -> dict:
    state = torch.load(path, map_location="cpu", weights_only=True)
    model.load_state_dict(state)  # strict: every name and shape
    return {k: v.detach().contiguous().float() for k, v in model.state_dict().items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nemo", required=True)
    ap.add_argument("--avatarposer")
    ap.add_argument("--out", default="weights")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    state = checked_state(args.nemo, HmdNemo())
    torch.save(state, os.path.join(args.out, "nemo.pt"))
    save_file(state, os.path.join(args.out, "nemo.safetensors"), metadata={"format": "pt", "model": "hmd-nemo"})
    print(f"nemo: {sum(v.numel() for v in state.values())} parameters -> {args.out}/nemo.pt, nemo.safetensors")
    if args.avatarposer:
        ap_state = checked_state(args.avatarposer, AvatarPoser())
        torch.save(ap_state, os.path.join(args.out, "avatarposer.pt"))
        print(f"avatarposer: {sum(v.numel() for v in ap_state.values())} parameters -> {args.out}/avatarposer.pt")


if __name__ == "__main__":
    main()
