"""Whole-clip, causal inference with either model, and the mapping of outputs to the world."""

import numpy as np
import torch
from safetensors.torch import load_file

from .avatarposer import WINDOW, AvatarPoser, avatarposer_input
from .geometry import ForwardKinematics, matrix_to_axis_angle, rot6d_to_matrix, yaw_matrix
from .losses import heading_to_world
from .model import HmdNemo


def load_weights(path: str) -> tuple[str, torch.nn.Module]:
    """A state_dict (.pt via torch.load(weights_only=True), or .safetensors); its keys say which model."""
    state = load_file(path) if path.endswith(".safetensors") else torch.load(path, map_location="cpu", weights_only=True)
    if "gru.0.weight_ih" in state:
        name, model = "nemo", HmdNemo()
    elif "linear_embedding.weight" in state:
        name, model = "avatarposer", AvatarPoser()
    else:
        raise ValueError(f"{path}: neither an HMD-NeMo nor an AvatarPoser state_dict")
    model.load_state_dict(state)
    return name, model.eval()


def head_joint_in_heading(features: torch.Tensor, eyes_from_head_m: torch.Tensor) -> torch.Tensor:
    """The tracked head joint [..., 3] in the heading frame: the headset minus its eye offset."""
    r_head = rot6d_to_matrix(features[..., 0, 0:6])
    return features[..., 0, 6:9] - (r_head @ eyes_from_head_m[:, None])[..., 0]


@torch.no_grad()
def predict_clips(name: str, model, clips: list[dict], fk: ForwardKinematics, fps: float, eyes_from_head_m: torch.Tensor, max_frames: int = 40000):
    """clips: dicts of features [T, 5, 18], observed [T, 2], heading_yaw [T], heading_origin_m [T, 3].
    Returns per clip (local rotation matrices [T, 22, 3, 3] with the root in the world, joints [T, 22, 3] world)."""
    results = [None] * len(clips)
    order = sorted(range(len(clips)), key=lambda c: len(clips[c]["features"]))
    groups, current = [], []
    for c in order:  # sorted by length: a group's padded size is its count x its last length
        if current and (len(current) + 1) * len(clips[c]["features"]) > max_frames:
            groups.append(current)
            current = []
        current.append(c)
    groups.append(current)
    for group in groups:
        t_max = max(len(clips[c]["features"]) for c in group)
        feats = torch.zeros(len(group), t_max, 5, 18)
        obs = torch.ones(len(group), t_max, 2, dtype=torch.bool)
        for i, c in enumerate(group):
            n = len(clips[c]["features"])
            feats[i, :n] = clips[c]["features"]
            obs[i, :n] = clips[c]["observed"]
        if name == "nemo":
            out = model(feats, obs)
            rot6d, root = out["rot6d"], out["root_m"]
        else:
            rot6d = avatarposer_windows(model, avatarposer_input(feats, fps))
            rel = fk(rot6d_to_matrix(rot6d), torch.zeros(*rot6d.shape[:2], 3))
            root = head_joint_in_heading(feats, eyes_from_head_m) - rel[..., 15, :]
        local = rot6d_to_matrix(rot6d)
        joints_h = fk(local, root)
        for i, c in enumerate(group):
            n = len(clips[c]["features"])
            yaw, origin = clips[c]["heading_yaw"], clips[c]["heading_origin_m"]
            world_local = local[i, :n].clone()
            world_local[:, 0] = yaw_matrix(yaw) @ world_local[:, 0]
            results[c] = (world_local, heading_to_world(joints_h[i, :n], yaw, origin))
    return results


def avatarposer_windows(model, x: torch.Tensor) -> torch.Tensor:
    """Causal AvatarPoser over [B, T, 54]: a growing prefix for the first WINDOW frames, then a
    sliding window; returns [B, T, 22, 6]."""
    b, t, _ = x.shape
    out = torch.zeros(b, t, 22, 6)
    for k in range(min(t, WINDOW - 1)):
        out[:, k] = model(x[:, : k + 1])
    if t >= WINDOW:
        windows = x.unfold(1, WINDOW, 1).permute(0, 1, 3, 2)  # [B, T-W+1, W, 54]
        flat = windows.reshape(-1, WINDOW, x.shape[-1])
        preds = torch.cat([model(flat[i : i + 4096]) for i in range(0, len(flat), 4096)])
        out[:, WINDOW - 1 :] = preds.view(b, t - WINDOW + 1, 22, 6)
    return out


def axis_angle(local: torch.Tensor) -> np.ndarray:
    return matrix_to_axis_angle(local).numpy()
