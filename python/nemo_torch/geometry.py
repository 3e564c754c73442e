"""Rotations and forward kinematics on NeMo-22, batched in torch.

6D layout: the first two columns of the rotation matrix, column 0 first (as nemo-core's
`rotation.rs`); decoding is Gram-Schmidt. The skeleton (offsets, parents) is read from the
prepared file, never re-declared here.
"""

import torch


def rot6d_to_matrix(r6: torch.Tensor) -> torch.Tensor:
    """[..., 6] -> [..., 3, 3] with columns b1, b2, b1 x b2."""
    a1, a2 = r6[..., 0:3], r6[..., 3:6]
    b1 = torch.nn.functional.normalize(a1, dim=-1, eps=1e-8)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1, eps=1e-8)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


def matrix_to_rot6d(m: torch.Tensor) -> torch.Tensor:
    """[..., 3, 3] -> [..., 6]: column 0 then column 1."""
    return torch.cat([m[..., :, 0], m[..., :, 1]], dim=-1)


def matrix_to_axis_angle(m: torch.Tensor) -> torch.Tensor:
    """[..., 3, 3] -> [..., 3] axis * angle, angle in [0, pi] (via the quaternion, stable)."""
    q = matrix_to_quaternion(m)
    v, w = q[..., 1:], q[..., :1]
    s = v.norm(dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(s, w)
    return torch.where(s > 1e-8, v * angle / s.clamp_min(1e-8), 2.0 * v)


def matrix_to_quaternion(m: torch.Tensor) -> torch.Tensor:
    """[..., 3, 3] -> [..., 4] (w, x, y, z), w >= 0."""
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    candidates = torch.stack(
        [
            torch.stack([1 + m00 + m11 + m22, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], -1),
            torch.stack([m[..., 2, 1] - m[..., 1, 2], 1 + m00 - m11 - m22, m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], -1),
            torch.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0], 1 - m00 + m11 - m22, m[..., 1, 2] + m[..., 2, 1]], -1),
            torch.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], 1 - m00 - m11 + m22], -1),
        ],
        dim=-2,
    )
    traces = torch.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    best = traces.argmax(-1, keepdim=True)
    q = torch.gather(candidates, -2, best[..., None].expand(*best.shape, 4)).squeeze(-2)
    q = torch.nn.functional.normalize(q, dim=-1)
    return torch.where(q[..., :1] < 0, -q, q)


def yaw_matrix(yaw: torch.Tensor) -> torch.Tensor:
    """Rotation about +Y by yaw [rad]: [...] -> [..., 3, 3]."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    z, o = torch.zeros_like(yaw), torch.ones_like(yaw)
    return torch.stack([torch.stack([c, z, s], -1), torch.stack([z, o, z], -1), torch.stack([-s, z, c], -1)], -2)


class ForwardKinematics(torch.nn.Module):
    """NeMo-22 FK: local rotation matrices [..., 22, 3, 3] + root [..., 3] -> joints [..., 22, 3]."""

    def __init__(self, offsets_m: torch.Tensor, parents: list[int]):
        super().__init__()
        self.register_buffer("offsets_m", offsets_m.float(), persistent=False)
        self.parents = parents

    def forward(self, local: torch.Tensor, root_m: torch.Tensor) -> torch.Tensor:
        world_r = [local[..., 0, :, :]]
        world_p = [root_m]
        for j in range(1, len(self.parents)):
            p = self.parents[j]
            world_p.append(world_p[p] + (world_r[p] @ self.offsets_m[j][:, None])[..., 0])
            world_r.append(world_r[p] @ local[..., j, :, :])
        return torch.stack(world_p, dim=-2)
