"""Carried state (`train.py --carry-state`): windows that continue each other are one stream."""

import numpy as np
import torch

from nemo_torch.augment import IDENTITY_6D, JOINT_MIRROR, SIGN_3
from nemo_torch.data import load_prepared
from nemo_torch.lanes import LaneSampler
from nemo_torch.model import CarriedState, HmdNemo

torch.manual_seed(0)


def _stream(b, t):
    features = torch.randn(b, t, 5, 18)
    observed = torch.rand(b, t, 2) > 0.4
    return features, observed


def test_two_carried_windows_are_one_window():
    m = HmdNemo().eval()
    features, observed = _stream(3, 30)
    with torch.no_grad():
        whole = m(features, observed)
        first = m(features[:, :12], observed[:, :12])
        second = m(features[:, 12:], observed[:, 12:], first["state"])
    for key in ("rot6d", "root_m", "forecast", "tokens"):
        joined = torch.cat([first[key], second[key]], 1)
        assert torch.allclose(joined, whole[key], atol=1e-5), key


def test_an_all_observed_window_carries_what_the_recurrent_path_would():
    m = HmdNemo().eval()
    features, observed = _stream(2, 20)
    observed[:, :10] = True  # the first window takes the batched path, the second the recurrent one
    with torch.no_grad():
        whole = m(features, observed)
        first = m(features[:, :10], observed[:, :10])
        second = m(features[:, 10:], observed[:, 10:], first["state"])
    assert torch.allclose(second["rot6d"], whole["rot6d"][:, 10:], atol=1e-5)
    assert torch.allclose(second["forecast"], whole["forecast"][:, 10:], atol=1e-5)


def test_fresh_lanes_ignore_the_carried_values():
    m = HmdNemo().eval()
    features, observed = _stream(2, 8)
    garbage = CarriedState(torch.randn(5, 2, 256), torch.randn(2, 2, 128), torch.tensor([True, False]))
    with torch.no_grad():
        alone = m(features, observed)
        mixed = m(features, observed, garbage)
    assert torch.equal(mixed["rot6d"][0], alone["rot6d"][0])
    assert not torch.allclose(mixed["rot6d"][1], alone["rot6d"][1], atol=1e-3)


def _lanes(path, seed=3):
    data = load_prepared(path)
    return data, LaneSampler(data, list(range(len(data.clips))), lanes=8, ht_fraction=0.5, length=10, seed=seed,
                             mirror_probability=0.5, hand_dropout=0.25)


def _carry_zero(sampler):
    sampler.carry(CarriedState(torch.zeros_like(sampler.hidden), torch.zeros_like(sampler.pending), sampler.fresh))


def test_lanes_walk_their_clips_window_after_window(small_prepared):
    data, sampler = _lanes(small_prepared)
    truth = torch.from_numpy(data.tensors["joints_world_m"])
    mirrored = torch.from_numpy(sampler.mirrored.copy())
    starts = sampler.next_start.copy()
    first = sampler.batch()
    assert first["state"].fresh.all()
    _carry_zero(sampler)
    second = sampler.batch()
    continuing = ~second["state"].fresh
    assert continuing.any()
    for lane in torch.nonzero(continuing).flatten().tolist():
        s = int(starts[lane]) + 10
        expected = truth[s : s + 10]
        if mirrored[lane]:  # the mirrored lanes stay mirrored: their truth is the reflected one
            expected = (expected * SIGN_3)[:, JOINT_MIRROR]
        assert torch.equal(second["joints_world_m"][lane], expected), lane


def test_a_hand_tracked_across_the_window_boundary_keeps_its_velocity(small_prepared):
    data, sampler = _lanes(small_prepared, seed=5)
    sampler.mirrored[:] = False  # unmirrored, so the features compare with the MC ones directly
    sampler.batch()
    _carry_zero(sampler)
    checked = 0
    for _ in range(6):
        prev_seen = sampler.seen_last.clone()
        b = sampler.batch()
        _carry_zero(sampler)
        for lane in range(b["n_ht"]):
            if b["state"].fresh[lane]:
                continue
            for hand in range(2):
                if not b["observed"][lane, 0, hand]:
                    continue
                v = b["features"][lane, 0, 1 + hand, 9:18]
                if prev_seen[lane, hand]:
                    assert torch.equal(v, b["mc_features"][lane, 0, 1 + hand, 9:18])
                else:
                    assert torch.equal(v[:6], IDENTITY_6D) and torch.equal(v[6:], torch.zeros(3))
                checked += 1
    assert checked > 0


def test_lanes_resume_where_they_stopped(small_prepared):
    _, a = _lanes(small_prepared)
    _, b = _lanes(small_prepared)
    a.batch()
    _carry_zero(a)
    b.load_state_dict(a.state_dict())
    x, y = a.batch(), b.batch()
    for key in ("features", "observed", "joints_world_m"):
        assert torch.equal(x[key], y[key]), key
    assert np.array_equal(a.next_start, b.next_start)


def test_a_pool_draws_distinct_lanes_and_carries_each_lanes_state_back_to_it(small_prepared):
    data = load_prepared(small_prepared)
    sampler = LaneSampler(data, list(range(len(data.clips))), lanes=4, ht_fraction=0.5, length=10, seed=2, pool=12)
    truth = torch.from_numpy(data.tensors["joints_world_m"])
    last_start = {}
    for step in range(8):
        b = sampler.batch()
        chosen = sampler.chosen.copy()
        assert len(set(chosen.tolist())) == 4
        assert all(lane in sampler.pool_ht for lane in chosen[:2]) and all(lane in sampler.pool_mc for lane in chosen[2:])
        for i, lane in enumerate(chosen.tolist()):
            start = int(sampler.next_start[lane]) - 10
            if not b["state"].fresh[i]:
                assert start == last_start[lane] + 10, (step, lane)  # the lane's next window, however many steps later
                assert torch.equal(b["state"].hidden[:, i], torch.full((5, 256), float(lane)))
            last_start[lane] = start
            if not sampler.mirrored[lane]:
                assert torch.equal(b["joints_world_m"][i], truth[start : start + 10])
        # Mark each lane's carried state with its own number, to find it again when it is drawn.
        marks = torch.tensor(chosen, dtype=torch.float32)
        sampler.carry(CarriedState(marks[None, :, None].expand(5, 4, 256), marks[:, None, None].expand(4, 2, 128), b["state"].fresh))
    assert len(last_start) > 4  # more lanes than one batch's took part
