"""The prepared dataset written by `nemo prepare`, and 40-frame training windows from it."""

import json
from dataclasses import dataclass

import numpy as np
import torch
from safetensors.numpy import load_file
from safetensors import safe_open

FORMAT = "nemo-prepared"
FORMAT_VERSION = "1"


@dataclass
class Prepared:
    """All tensors of one prepared split (numpy, frames concatenated over clips)."""

    tensors: dict
    clips: list
    fps: float
    meta: dict

    @property
    def clip_offsets(self) -> np.ndarray:
        return self.tensors["clip_offsets"]

    @property
    def parents(self) -> list[int]:
        return [int(p) for p in self.tensors["skeleton_parents"]]

    @property
    def offsets_m(self) -> torch.Tensor:
        return torch.from_numpy(self.tensors["skeleton_offsets_m"])

    def clip_slice(self, c: int) -> slice:
        return slice(int(self.clip_offsets[c]), int(self.clip_offsets[c + 1]))


def load_prepared(path: str) -> Prepared:
    with safe_open(path, "np") as f:
        meta = f.metadata() or {}
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: not a nemo prepared file (format {meta.get('format')!r})")
    if meta.get("version") != FORMAT_VERSION:
        raise ValueError(f"{path}: prepared format version {meta.get('version')}, this code reads {FORMAT_VERSION}: run `nemo prepare` again")
    return Prepared(tensors=load_file(path), clips=json.loads(meta["clips"]), fps=float(meta["fps"]), meta=meta)


class WindowSampler:
    """Random windows of `length` frames that never cross a clip boundary.

    Each batch holds `batch` windows; the first `ht_fraction` of them use the HT inputs and
    visibility, the rest MC (both hands tracked). Windows are drawn uniformly over all
    valid start frames, so long clips weigh by their length.
    """

    def __init__(self, data: Prepared, clips: list[int], length: int = 40, seed: int = 0):
        self.data = data
        self.length = length
        starts = []
        for c in clips:
            s = data.clip_slice(c)
            if s.stop - s.start >= length:
                starts.append(np.arange(s.start, s.stop - length + 1))
        self.starts = np.concatenate(starts)
        self.rng = np.random.default_rng(seed)
        self.t = window_tensors(data)

    def batch(self, batch: int, ht_fraction: float = 0.5, augment: "Augment | None" = None) -> dict:
        start = self.rng.choice(self.starts, size=batch)
        idx = torch.from_numpy(start[:, None] + np.arange(self.length)[None, :])
        n_ht = int(round(batch * ht_fraction))
        out = window_targets(self.t, idx, *scenario_inputs(self.t, idx, n_ht), n_ht)
        if augment is not None:
            out = augment.apply(out, self.rng)
        return out


# The prepared tensors a training window reads (`nemo prepare` writes them).
WINDOW_KEYS = ("features_mc", "features_ht", "visible_ht", "local_rot6d", "target_root_rot6d", "target_root_m",
               "joints_world_m", "heading_yaw_rad", "heading_origin_m")


def window_tensors(data: "Prepared") -> dict:
    """`WINDOW_KEYS` of a prepared set as torch tensors, shared by both samplers."""
    return {k: torch.from_numpy(np.ascontiguousarray(data.tensors[k])) for k in WINDOW_KEYS}


def scenario_inputs(t: dict, idx: torch.Tensor, n_ht: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The network's features and hand observations for windows `idx` [B, T]: the first `n_ht`
    under HT (the field-of-view simulation's), the rest under MC (both hands always tracked)."""
    batch, length = idx.shape
    ht = torch.zeros(batch, dtype=torch.bool)
    ht[:n_ht] = True
    features = torch.where(ht[:, None, None, None], t["features_ht"][idx], t["features_mc"][idx])
    observed = torch.where(ht[:, None, None], t["visible_ht"][idx].bool(), torch.ones(batch, length, 2, dtype=torch.bool))
    return features, observed


def window_targets(t: dict, idx: torch.Tensor, features: torch.Tensor, observed: torch.Tensor, n_ht: int) -> dict:
    mc = t["features_mc"][idx]
    local = t["local_rot6d"][idx].clone()
    local[..., 0, :] = t["target_root_rot6d"][idx]
    return {
        "features": features,
        "observed": observed,
        "n_ht": n_ht,
        "rot6d": local,  # [B, T, 22, 6], root orientation in the heading frame
        "root_m": t["target_root_m"][idx],
        "joints_world_m": t["joints_world_m"][idx],
        "heading_yaw": t["heading_yaw_rad"][idx],
        "heading_origin_m": t["heading_origin_m"][idx],
        "hands_next": mc[:, :, 1:3, 0:9],  # hands' rot6d + position, MC
        "mc_features": mc,  # what hand drop-outs show a hand with (augment.py)
    }


def validation_clips(data: Prepared, every: int = 20) -> tuple[list[int], list[int]]:
    """Split a prepared train set into (train, validation) clip indices, by a hash of each clip's
    name, so the split is the same whatever order or subset of clips a file holds."""
    import zlib

    val = [c for c, clip in enumerate(data.clips) if zlib.crc32(clip["name"].encode()) % every == 0]
    chosen = set(val)
    return [c for c in range(len(data.clips)) if c not in chosen], val
