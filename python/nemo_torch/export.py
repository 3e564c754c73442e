"""Export trained state_dicts as the shipped weights:

    python -m nemo_torch.export --nemo runs/nemo/best.pt --avatarposer runs/avatarposer/best.pt --out weights \
        [--version nemo-v5 --date 2026-12-18 [--commit-base COMMIT]]

writes `nemo.pt` (`torch.save(model.state_dict())`, as PyTorch users write it), `nemo.safetensors`
(the same names) and `avatarposer.pt`, after loading each into its model (so a name or shape
that does not fit fails here, not in a user's hands).

With `--version`, the release is named in `nemo.safetensors`'s header metadata (string
values): `version` (e.g. `nemo-v5`), `date` (`--date`, the release day, YYYY-MM-DD) and
`commit_base` (`--commit-base`, by default `git rev-parse --short HEAD`: the commit the release
is made on). The `.pt` files carry no metadata (a state_dict with an extra key no longer loads
strictly); the model card and CHANGELOG.md name their version.
"""

import argparse
import datetime
import os
import subprocess

import torch
from safetensors.torch import save_file

from .avatarposer import AvatarPoser
from .model import HmdNemo


def checked_state(path: str, model: torch.nn.Module) -> dict:
    state = torch.load(path, map_location="cpu", weights_only=True)
    model.load_state_dict(state)  # strict: every name and shape
    return {k: v.detach().contiguous().float() for k, v in model.state_dict().items()}


def head_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return out.stdout.strip()


def release_metadata(version: str | None, date: str | None, commit_base: str | None) -> dict:
    """The safetensors header metadata: format and model always, the release's names when given."""
    meta = {"format": "pt", "model": "hmd-nemo"}
    if version is None:
        if date is not None or commit_base is not None:
            raise SystemExit("--date and --commit-base name a release: give --version too")
        return meta
    if date is None:
        raise SystemExit("--version needs --date (YYYY-MM-DD)")
    try:
        datetime.date.fromisoformat(date)  # a malformed date fails here, not in the file
    except ValueError as e:
        raise SystemExit(f"--date {date}: not a YYYY-MM-DD date ({e})")
    meta.update(version=version, date=date, commit_base=commit_base or head_commit())
    return meta


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nemo", required=True)
    ap.add_argument("--avatarposer")
    ap.add_argument("--out", default="weights")
    ap.add_argument("--version", help="the release's name, e.g. nemo-v5 (written into nemo.safetensors)")
    ap.add_argument("--date", help="the release's date, YYYY-MM-DD (with --version)")
    ap.add_argument("--commit-base", help="the commit the release is made on (default: git rev-parse --short HEAD)")
    args = ap.parse_args(argv)
    meta = release_metadata(args.version, args.date, args.commit_base)
    os.makedirs(args.out, exist_ok=True)
    state = checked_state(args.nemo, HmdNemo())
    torch.save(state, os.path.join(args.out, "nemo.pt"))
    save_file(state, os.path.join(args.out, "nemo.safetensors"), metadata=meta)
    named = f" ({meta['version']}, {meta['date']}, on {meta['commit_base']})" if "version" in meta else ""
    print(f"nemo{named}: {sum(v.numel() for v in state.values())} parameters -> {args.out}/nemo.pt, nemo.safetensors")
    if args.avatarposer:
        ap_state = checked_state(args.avatarposer, AvatarPoser())
        torch.save(ap_state, os.path.join(args.out, "avatarposer.pt"))
        print(f"avatarposer: {sum(v.numel() for v in ap_state.values())} parameters -> {args.out}/avatarposer.pt")


if __name__ == "__main__":
    main()
