"""Training losses (DESIGN.md, "Decoder and losses")."""

import torch
import torch.nn.functional as F

from .geometry import ForwardKinematics, rot6d_to_matrix, yaw_matrix

# Weights: rotations and root in their own units (6D components, m); positions weigh 5x so a
# centimetre of joint error costs about what a degree of rotation does; velocities in m/s.
W_ROT, W_ROOT, W_POS, W_VEL, W_FORECAST = 1.0, 2.0, 5.0, 0.5, 0.5
# Off unless asked for (train --jerk-weight, --reentry-weight; DESIGN.md "Losses"): the jerk
# term in the jitter metric's unit (10^2 m/s^3), the re-entry term in m/s.
W_JERK, W_REENTRY = 0.0, 0.0


def jerk_1e2_m_s3(p: torch.Tensor, fps: float) -> torch.Tensor:
    """Third difference over frames (dim 1) x fps^3, in the jitter metric's 10^2 m/s^3."""
    return (p[:, 3:] - 3 * p[:, 2:-1] + 3 * p[:, 1:-2] - p[:, :-3]) * (fps**3 / 100.0)


def reentry_frames(observed: torch.Tensor) -> torch.Tensor:
    """[B, T, 2] hand visibility -> [B, T-1] float mask over velocity frames: the frame a hand
    comes back (visible after hidden) and the one after it, where the network used to snap."""
    back = observed[:, 1:] & ~observed[:, :-1]  # velocity frame t-1 -> t
    back = back.any(-1)
    after = torch.zeros_like(back)
    after[:, 1:] = back[:, :-1]
    return (back | after).float()


def heading_to_world(p: torch.Tensor, yaw: torch.Tensor, origin: torch.Tensor) -> torch.Tensor:
    """Points [..., J, 3] in the heading frame of each frame -> world."""
    return (yaw_matrix(yaw)[..., None, :, :] @ p[..., None])[..., 0] + origin[..., None, :]


def world_to_heading(p: torch.Tensor, yaw: torch.Tensor, origin: torch.Tensor) -> torch.Tensor:
    return (yaw_matrix(yaw).transpose(-1, -2)[..., None, :, :] @ (p - origin[..., None, :])[..., None])[..., 0]


def nemo_loss(out: dict, batch: dict, fk: ForwardKinematics, fps: float, w_rot: float = W_ROT, w_jerk: float = W_JERK,
              w_reentry: float = W_REENTRY) -> tuple[torch.Tensor, dict]:
    rot6d = out["rot6d"].float()
    root = out["root_m"].float()
    joints_h = fk(rot6d_to_matrix(rot6d), root)
    gt_h = world_to_heading(batch["joints_world_m"], batch["heading_yaw"], batch["heading_origin_m"])
    joints_w = heading_to_world(joints_h, batch["heading_yaw"], batch["heading_origin_m"])
    vel = (joints_w[:, 1:] - joints_w[:, :-1]) * fps
    vel_gt = (batch["joints_world_m"][:, 1:] - batch["joints_world_m"][:, :-1]) * fps
    parts = {
        "rot": F.l1_loss(rot6d, batch["rot6d"]),
        "root": F.l1_loss(root, batch["root_m"]),
        "pos": F.l1_loss(joints_h, gt_h),
        "vel": F.l1_loss(vel, vel_gt),
        "forecast": F.l1_loss(out["forecast"][:, :-1].float(), batch["hands_next"][:, 1:]),
    }
    total = w_rot * parts["rot"] + W_ROOT * parts["root"] + W_POS * parts["pos"] + W_VEL * parts["vel"] + W_FORECAST * parts["forecast"]
    if w_jerk > 0:
        # Matching the truth's jerk (not driving it to zero) smooths the shimmer without
        # flattening real fast motion.
        parts["jerk"] = F.l1_loss(jerk_1e2_m_s3(joints_w, fps), jerk_1e2_m_s3(batch["joints_world_m"], fps))
        total = total + w_jerk * parts["jerk"]
    if w_reentry > 0:
        mask = reentry_frames(batch["observed"])
        per_frame = (vel - vel_gt).abs().mean(dim=(-1, -2))  # [B, T-1]
        parts["reentry"] = (per_frame * mask).sum() / mask.sum().clamp(min=1.0)
        total = total + w_reentry * parts["reentry"]
    return total, parts


def avatarposer_loss(rot6d: torch.Tensor, batch: dict, fk: ForwardKinematics) -> tuple[torch.Tensor, dict]:
    """AvatarPoser's: 0.02 L1(root orientation) + L1(local rotations) + L1(FK positions, root-relative)."""
    gt = batch["rot6d"][:, -1]
    rot6d = rot6d.float()
    zero = torch.zeros(rot6d.shape[0], 3)
    p = fk(rot6d_to_matrix(rot6d), zero)
    p_gt = fk(rot6d_to_matrix(gt), zero)
    parts = {"root": F.l1_loss(rot6d[:, 0], gt[:, 0]), "rot": F.l1_loss(rot6d[:, 1:], gt[:, 1:]), "pos": F.l1_loss(p, p_gt)}
    return 0.02 * parts["root"] + parts["rot"] + parts["pos"], parts
