"""The prepared file as PyTorch reads it, and torch FK against the Rust FK that wrote it."""

import math

import numpy as np
import torch

from nemo_torch.data import WindowSampler, load_prepared, validation_clips
from nemo_torch.geometry import ForwardKinematics, matrix_to_axis_angle, matrix_to_rot6d, rot6d_to_matrix, yaw_matrix
from nemo_torch.losses import heading_to_world, world_to_heading


def test_torch_fk_reproduces_the_prepared_joints(small_prepared):
    d = load_prepared(small_prepared)
    t = d.tensors
    fk = ForwardKinematics(d.offsets_m, d.parents)
    joints = fk(rot6d_to_matrix(torch.from_numpy(t["local_rot6d"])), torch.from_numpy(t["root_world_m"]))
    assert torch.allclose(joints, torch.from_numpy(t["joints_world_m"]), atol=1e-4)


def test_heading_frame_targets_map_back_to_the_world(small_prepared):
    t = load_prepared(small_prepared).tensors
    yaw, origin = torch.from_numpy(t["heading_yaw_rad"]), torch.from_numpy(t["heading_origin_m"])
    root_h = torch.from_numpy(t["target_root_m"])[:, None]
    assert torch.allclose(heading_to_world(root_h, yaw, origin)[:, 0], torch.from_numpy(t["root_world_m"]), atol=1e-4)
    root_rot = yaw_matrix(yaw) @ rot6d_to_matrix(torch.from_numpy(t["target_root_rot6d"]))
    assert torch.allclose(root_rot, rot6d_to_matrix(torch.from_numpy(t["local_rot6d"][:, 0])), atol=1e-4)
    p = torch.randn(4, 22, 3)
    assert torch.allclose(world_to_heading(heading_to_world(p, yaw[:4], origin[:4]), yaw[:4], origin[:4]), p, atol=1e-5)


def test_windows_stay_inside_clips_and_split_by_clip(small_prepared):
    d = load_prepared(small_prepared)
    train, val = validation_clips(d, every=3)
    assert set(train).isdisjoint(val) and sorted(train + val) == list(range(len(d.clips)))
    s = WindowSampler(d, list(range(len(d.clips))), length=20)
    b = s.batch(16, ht_fraction=0.5)
    assert b["features"].shape == (16, 20, 5, 18)
    assert b["observed"][8:].all(), "MC windows see both hands"
    # Every start lies in one clip with room for the window.
    offsets = d.clip_offsets
    for start in s.starts:
        c = np.searchsorted(offsets, start, side="right") - 1
        assert start + 20 <= offsets[c + 1]


def test_rotation_round_trips():
    m = rot6d_to_matrix(torch.randn(100, 6))
    assert torch.allclose(m.transpose(-1, -2) @ m, torch.eye(3).expand(100, 3, 3), atol=1e-5)
    assert torch.allclose(rot6d_to_matrix(matrix_to_rot6d(m)), m, atol=1e-5)
    aa = matrix_to_axis_angle(m)
    assert (aa.norm(dim=-1) <= math.pi + 1e-5).all()
    angle = torch.tensor([0.3, -2.0])
    rz = yaw_matrix(angle)
    assert torch.allclose(matrix_to_axis_angle(rz), torch.stack([torch.zeros(2), angle, torch.zeros(2)], -1), atol=1e-5)
