"""Mirroring and hand drop-outs (augment.py) on real prepared windows."""

import numpy as np
import torch

from nemo_torch.augment import IDENTITY_6D, JOINT_MIRROR, mirror, random_visibility
from nemo_torch.augment import Augment
from nemo_torch.data import WindowSampler, load_prepared
from nemo_torch.geometry import ForwardKinematics, rot6d_to_matrix
from nemo_torch.losses import heading_to_world, world_to_heading

LEFT_WRIST, RIGHT_WRIST = 20, 21


def windows(small_prepared, n=16):
    data = load_prepared(small_prepared)
    sampler = WindowSampler(data, list(range(len(data.clips))), seed=3)
    return data, sampler.batch(n, 0.5)


def test_mirroring_twice_is_the_identity(small_prepared):
    _, b = windows(small_prepared)
    every = torch.ones(b["features"].shape[0], dtype=torch.bool)
    twice = mirror(mirror(b, every), every)
    for k, v in b.items():
        if torch.is_tensor(v):
            assert torch.equal(twice[k], v), k
    once = mirror(b, every)
    assert not torch.equal(once["features"], b["features"])


def test_mirrored_fk_is_the_reflected_fk(small_prepared):
    data, b = windows(small_prepared)
    fk = ForwardKinematics(data.offsets_m, data.parents)
    m = mirror(b, torch.ones(b["features"].shape[0], dtype=torch.bool))
    joints_h = fk(rot6d_to_matrix(b["rot6d"]), b["root_m"])
    joints_h_m = fk(rot6d_to_matrix(m["rot6d"]), m["root_m"])
    reflected = (joints_h * torch.tensor([-1.0, 1.0, 1.0]))[:, :, JOINT_MIRROR]
    assert torch.allclose(joints_h_m, reflected, atol=1e-5)
    # The mirrored heading frame maps the mirrored targets onto the mirrored world joints.
    world = heading_to_world(joints_h_m, m["heading_yaw"], m["heading_origin_m"])
    assert torch.allclose(world, m["joints_world_m"], atol=2e-3), (world - m["joints_world_m"]).abs().max()


def test_mirrored_hand_features_follow_the_mirrored_wrists(small_prepared):
    _, b = windows(small_prepared)
    m = mirror(b, torch.ones(b["features"].shape[0], dtype=torch.bool))
    n_ht = b["n_ht"]
    wrists = world_to_heading(m["joints_world_m"], m["heading_yaw"], m["heading_origin_m"])
    # MC windows: every hand tracked, its position feature is the wrist in the heading frame.
    assert torch.allclose(m["features"][n_ht:, :, 1, 6:9], wrists[n_ht:, :, LEFT_WRIST], atol=1e-4)
    assert torch.allclose(m["features"][n_ht:, :, 2, 6:9], wrists[n_ht:, :, RIGHT_WRIST], atol=1e-4)


def test_random_visibility_has_every_kind_of_gap():
    rng = np.random.default_rng(0)
    patterns = [random_visibility(rng, 40) for _ in range(400)]
    assert any(p.all() for p in patterns) and any((~p).all() for p in patterns)
    assert any((~p[:-1] & p[1:]).any() for p in patterns), "no hand comes back mid-window"
    singles = [p for p in patterns if any((p[i - 1] and not p[i] and p[i + 1]) for i in range(1, 39))]
    assert singles, "no one-frame gap"


def test_dropped_hands_are_zero_and_come_back_without_velocity(small_prepared):
    _, b = windows(small_prepared, 32)
    out = Augment(mirror_probability=0.0, hand_dropout=1.0).apply(b, np.random.default_rng(1))
    f, seen = out["features"], out["observed"]
    for i in range(out["n_ht"]):
        for hand in range(2):
            for slot in (1 + hand, 3 + hand):
                assert (f[i, ~seen[i, :, hand], slot] == 0).all()
                assert torch.equal(f[i, seen[i, :, hand], slot, 6:9], b["mc_features"][i, seen[i, :, hand], slot, 6:9])
            back = seen[i, 1:, hand] & ~seen[i, :-1, hand]
            t = torch.nonzero(back)[:, 0] + 1
            assert torch.equal(f[i, t, 1 + hand, 9:15], IDENTITY_6D.expand(len(t), 6))
    assert torch.equal(out["features"][out["n_ht"]:], b["features"][b["n_ht"]:]), "MC windows must not change"


def test_frames_since_seen():
    from nemo_torch.forecast_curve import frames_since_seen

    v = np.array([False, False, True, False, False, True, True, False])
    assert frames_since_seen(v).tolist() == [1, 2, 0, 1, 2, 0, 0, 1]
