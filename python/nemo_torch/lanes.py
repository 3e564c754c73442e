"""Training windows that continue each other: `train.py --carry-state` (HMD-NeMo only).

`WindowSampler` cuts every window from a fresh state, but a stream at test time is seconds or
minutes into its clip, and on validation the v16 weights were 0.6 cm worse under HT on the same
frames cut as fresh 40-frame windows than streamed (5.0 against 3.7 cm in a window's first ten
frames, 3.9 against 3.6 in its last ten): with fresh windows most of what training asks of the
network is the warm-up a stream has long finished. Here each of the batch's lanes walks one
clip window after window from the clip's first frame, as `nemo eval` streams it, and the
network's state is carried from each window to the next (truncated back-propagation through
time: the gradient stops at the window). A lane that reaches its clip's end starts another
clip, chosen uniformly, from its first frame and a fresh state; a lane walks its clip from a
random window at the run's start, so the lanes do not restart together. The frames seen per
step are the same (lanes × window), and so is the work.

A lane keeps what makes a stream one stream: HT or MC for good (the first `ht_fraction` of the
lanes are HT), and mirrored or not for its whole clip. Hand drop-outs still draw a new pattern
per window (augment.py); where a hand is tracked at a window's first frame, that frame's
velocities say whether it was tracked at the last frame of the window before, as `nemo
prepare` writes a hand that reappears (`continue_visibility`).
"""

import numpy as np
import torch

from .augment import IDENTITY_6D, drop_hands, mirror
from .data import Prepared, window_targets
from .model import EMBED, HIDDEN, INPUTS, CarriedState


def continue_visibility(batch: dict, seen_before: torch.Tensor, continuing: torch.Tensor) -> dict:
    """HT windows (the first `n_ht`) of lanes that continue (`continuing` [B]): each tracked
    hand's velocities at frame 0 become the tracked ones (MC) if it was tracked at the window
    before's last frame (`seen_before` [B, 2]), and zero (identity rotational velocity) if not."""
    out = dict(batch)
    features = batch["features"].clone()
    mc = batch["mc_features"]
    for b in range(batch["n_ht"]):
        if not continuing[b]:
            continue
        for hand in range(2):
            if not batch["observed"][b, 0, hand]:
                continue
            for slot in (1 + hand, 3 + hand):
                if seen_before[b, hand]:
                    features[b, 0, slot, 9:18] = mc[b, 0, slot, 9:18]
                else:
                    features[b, 0, slot, 9:15] = IDENTITY_6D
                    features[b, 0, slot, 15:18] = 0.0
    out["features"] = features
    return out


class LaneSampler:
    """`lanes` streams of `length`-frame windows over `clips` (see the module doc)."""

    def __init__(self, data: Prepared, clips: list[int], lanes: int, ht_fraction: float, length: int = 40, seed: int = 0,
                 mirror_probability: float = 0.0, hand_dropout: float = 0.0):
        self.data = data
        self.length = length
        self.n_ht = int(round(lanes * ht_fraction))
        self.mirror_probability = mirror_probability
        self.hand_dropout = hand_dropout
        spans = [data.clip_slice(c) for c in clips]
        self.spans = np.array([(s.start, s.stop) for s in spans if s.stop - s.start >= length], dtype=np.int64)
        self.rng = np.random.default_rng(seed)
        t = data.tensors
        self.t = {k: torch.from_numpy(np.ascontiguousarray(t[k])) for k in
                  ["features_mc", "features_ht", "visible_ht", "local_rot6d", "target_root_rot6d", "target_root_m", "joints_world_m", "heading_yaw_rad", "heading_origin_m"]}
        # Per lane: the frame its next window starts at, the end of its clip, whether it is
        # mirrored, whether each hand was tracked at its last frame (before mirroring), and
        # whether its next window starts a stream.
        self.next_start = np.zeros(lanes, dtype=np.int64)
        self.clip_end = np.zeros(lanes, dtype=np.int64)
        self.mirrored = np.zeros(lanes, dtype=bool)
        self.seen_last = torch.zeros(lanes, 2, dtype=torch.bool)
        self.fresh = torch.ones(lanes, dtype=torch.bool)
        self.hidden = torch.zeros(INPUTS, lanes, HIDDEN)
        self.pending = torch.zeros(lanes, 2, EMBED)
        for lane in range(lanes):
            self._start_clip(lane, anywhere=True)

    def _start_clip(self, lane: int, anywhere: bool = False):
        start, stop = self.spans[self.rng.integers(len(self.spans))]
        if anywhere:  # a whole window's start inside the clip, on the window grid from its first frame
            start = start + self.length * self.rng.integers((stop - start) // self.length)
        self.next_start[lane], self.clip_end[lane] = start, stop
        self.mirrored[lane] = self.rng.random() < self.mirror_probability
        self.fresh[lane] = True

    def batch(self) -> dict:
        """The lanes' next windows, with `state` (a `CarriedState`) to start them from."""
        lanes = len(self.next_start)
        for lane in range(lanes):
            if self.next_start[lane] + self.length > self.clip_end[lane]:
                self._start_clip(lane)
        idx = torch.from_numpy(self.next_start[:, None] + np.arange(self.length)[None, :])
        ht = torch.zeros(lanes, dtype=torch.bool)
        ht[: self.n_ht] = True
        features = torch.where(ht[:, None, None, None], self.t["features_ht"][idx], self.t["features_mc"][idx])
        observed = torch.where(ht[:, None, None], self.t["visible_ht"][idx].bool(), torch.ones(lanes, self.length, 2, dtype=torch.bool))
        out = window_targets(self.t, idx, features, observed, self.n_ht)
        if self.hand_dropout > 0:
            mc = out["mc_features"]
            mc_hands = torch.stack([torch.stack([mc[:, :, 1], mc[:, :, 3]], 2), torch.stack([mc[:, :, 2], mc[:, :, 4]], 2)], 2)
            out = drop_hands(out, mc_hands, self.rng, self.hand_dropout)
        out = continue_visibility(out, self.seen_last, ~self.fresh)
        self.seen_last = out["observed"][:, -1].clone()
        out = mirror(out, torch.from_numpy(self.mirrored))
        out["state"] = CarriedState(self.hidden, self.pending, self.fresh.clone())
        self.next_start += self.length
        return out

    def carry(self, state: CarriedState):
        """The state the network ended the last batch's windows in (detached here)."""
        self.hidden, self.pending = state.hidden.detach().clone(), state.pending.detach().clone()
        self.fresh[:] = False

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "next_start": self.next_start.copy(), "clip_end": self.clip_end.copy(),
                "mirrored": self.mirrored.copy(), "seen_last": self.seen_last.clone(), "fresh": self.fresh.clone(),
                "hidden": self.hidden.clone(), "pending": self.pending.clone()}

    def load_state_dict(self, s: dict):
        self.rng.bit_generator.state = s["rng"]
        self.next_start, self.clip_end, self.mirrored = s["next_start"].copy(), s["clip_end"].copy(), s["mirrored"].copy()
        self.seen_last, self.fresh = s["seen_last"].clone(), s["fresh"].clone()
        self.hidden, self.pending = s["hidden"].clone(), s["pending"].clone()
