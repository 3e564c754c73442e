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

With a lane per batch row, consecutive batches hold the same clips (a lane stays about ten steps
in a train clip, a median of 242 frames) where random windows share none, so Adam's momentum
averages over a fifth as many clips. `pool` keeps more lanes than a batch holds and draws each
step's at random (HT lanes for the HT rows, MC for the MC rows): a lane then waits about
pool / batch steps between its windows, its state computed by weights that many steps old.

A lane keeps what makes a stream one stream: HT or MC for good (the first `ht_fraction` of the
lanes are HT), and mirrored or not for its whole clip. Hand drop-outs still draw a new pattern
per window (augment.py); where a hand is tracked at a window's first frame, that frame's
velocities say whether it was tracked at the last frame of the window before, as `nemo
prepare` writes a hand that reappears (`continue_visibility`).
"""

import numpy as np
import torch

from .augment import IDENTITY_6D, drop_hands, mc_hands, mirror
from .data import Prepared, scenario_inputs, window_targets, window_tensors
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
    """Batches of `lanes` windows of `length` frames, from a pool of `pool` streams over `clips`
    (default: as many as the batch; see the module doc)."""

    def __init__(self, data: Prepared, clips: list[int], lanes: int, ht_fraction: float, length: int = 40, seed: int = 0,
                 mirror_probability: float = 0.0, hand_dropout: float = 0.0, pool: int | None = None):
        self.data = data
        self.length = length
        self.lanes = lanes
        pool = pool or lanes
        if pool < lanes:
            raise ValueError(f"a pool of {pool} lanes cannot fill a batch of {lanes}")
        self.n_ht = int(round(lanes * ht_fraction))
        # Pool lanes are HT or MC for good, in the batch's proportion.
        self.pool_ht = np.arange(int(round(pool * ht_fraction)))
        self.pool_mc = np.arange(len(self.pool_ht), pool)
        self.chosen = np.arange(lanes)
        self.mirror_probability = mirror_probability
        self.hand_dropout = hand_dropout
        spans = [data.clip_slice(c) for c in clips]
        self.spans = np.array([(s.start, s.stop) for s in spans if s.stop - s.start >= length], dtype=np.int64)
        self.rng = np.random.default_rng(seed)
        self.t = window_tensors(data)
        # Per lane: the frame its next window starts at, the end of its clip, whether it is
        # mirrored, whether each hand was tracked at its last frame (before mirroring), and
        # whether its next window starts a stream.
        self.next_start = np.zeros(pool, dtype=np.int64)
        self.clip_end = np.zeros(pool, dtype=np.int64)
        self.mirrored = np.zeros(pool, dtype=bool)
        self.seen_last = torch.zeros(pool, 2, dtype=torch.bool)
        self.fresh = torch.ones(pool, dtype=torch.bool)
        self.hidden = torch.zeros(INPUTS, pool, HIDDEN)
        self.pending = torch.zeros(pool, 2, EMBED)
        for lane in range(pool):
            self._start_clip(lane, anywhere=True)

    def _start_clip(self, lane: int, anywhere: bool = False):
        start, stop = self.spans[self.rng.integers(len(self.spans))]
        if anywhere:  # a whole window's start inside the clip, on the window grid from its first frame
            start = start + self.length * self.rng.integers((stop - start) // self.length)
        self.next_start[lane], self.clip_end[lane] = start, stop
        self.mirrored[lane] = self.rng.random() < self.mirror_probability
        self.fresh[lane] = True

    def batch(self) -> dict:
        """The next windows of `lanes` pool lanes (HT ones first), with `state` (a
        `CarriedState`) to start them from. With a pool larger than the batch the lanes are drawn
        at random each step, so consecutive batches share few clips (`chosen` names them)."""
        lanes = self.lanes
        if len(self.next_start) == lanes:
            self.chosen = np.arange(lanes)
        else:
            self.chosen = np.concatenate([self.rng.choice(self.pool_ht, self.n_ht, replace=False),
                                          self.rng.choice(self.pool_mc, lanes - self.n_ht, replace=False)])
        c = self.chosen
        for lane in c:
            if self.next_start[lane] + self.length > self.clip_end[lane]:
                self._start_clip(lane)
        idx = torch.from_numpy(self.next_start[c, None] + np.arange(self.length)[None, :])
        out = window_targets(self.t, idx, *scenario_inputs(self.t, idx, self.n_ht), self.n_ht)
        if self.hand_dropout > 0:
            out = drop_hands(out, mc_hands(out["mc_features"]), self.rng, self.hand_dropout)
        ct = torch.from_numpy(c)
        out = continue_visibility(out, self.seen_last[ct], ~self.fresh[ct])
        self.seen_last[ct] = out["observed"][:, -1]
        out = mirror(out, torch.from_numpy(self.mirrored[c]))
        out["state"] = CarriedState(self.hidden[:, ct], self.pending[ct], self.fresh[ct].clone())
        self.next_start[c] += self.length
        return out

    def carry(self, state: CarriedState):
        """The state the network ended the last batch's windows in, back to their lanes."""
        ct = torch.from_numpy(self.chosen)
        self.hidden[:, ct] = state.hidden.detach()
        self.pending[ct] = state.pending.detach()
        self.fresh[ct] = False

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state, "chosen": self.chosen.copy(), "next_start": self.next_start.copy(), "clip_end": self.clip_end.copy(),
                "mirrored": self.mirrored.copy(), "seen_last": self.seen_last.clone(), "fresh": self.fresh.clone(),
                "hidden": self.hidden.clone(), "pending": self.pending.clone()}

    def load_state_dict(self, s: dict):
        self.rng.bit_generator.state = s["rng"]
        # Checkpoints from before pools (v17's) hold no draw: their lanes were the batch's rows.
        self.chosen = s["chosen"].copy() if "chosen" in s else np.arange(self.lanes)
        self.next_start, self.clip_end, self.mirrored = s["next_start"].copy(), s["clip_end"].copy(), s["mirrored"].copy()
        self.seen_last, self.fresh = s["seen_last"].clone(), s["fresh"].clone()
        self.hidden, self.pending = s["hidden"].clone(), s["pending"].clone()
