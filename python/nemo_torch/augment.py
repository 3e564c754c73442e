"""Training augmentations (DESIGN.md, "Augmentation"): left-right mirroring and hand-visibility
drop-outs.

Mirroring reflects a window across the body's sagittal plane. Every quantity nemo trains on is
expressed either in the world or in a per-frame heading frame whose yaw is about +Y, and the
reflection M = diag(-1, 1, 1) maps both consistently: a world point p -> Mp, a rotation
R -> M R M, a heading yaw -> -yaw with its origin -> M o (so heading-frame quantities reflect
with the same M). In the 6D layout (first two columns of R) M R M is a sign flip
[+, -, -, -, +, +]; positions and velocities flip x. Left and right then swap: hands, inputs,
joints, visibility. NeMo-22's offsets are mirror-symmetric and the eye offset lies on the
mid-plane, so the mirrored window is exactly the window a mirrored performer would give.

Hand drop-outs: the field of view alone hides a hand in 90-95 % of HT frames and rarely shows
the transitions the mask tokens must learn (hidden for one frame, for a second, for the whole
window, coming back mid-window). With probability `dropout`, a hand of an HT window gets a new
visibility pattern: alternating hidden and visible runs whose lengths are drawn
log-uniformly from 1 to 120 frames (60 Hz), starting in either state. Visible frames take the
hand's always-tracked (MC) features, hidden ones are zero, and the first frame back after a gap
has zero velocity (identity rotational velocity), exactly as `nemo prepare` writes a hand that
reappears.
"""

from dataclasses import dataclass

import numpy as np
import torch

# 6D and 3-vector signs of the reflection (see the module doc).
SIGN_6D = torch.tensor([1.0, -1.0, -1.0, -1.0, 1.0, 1.0])
SIGN_3 = torch.tensor([-1.0, 1.0, 1.0])
# Per input: [rotation 6D, position, rotational velocity 6D, positional velocity].
SIGN_FEATURES = torch.cat([SIGN_6D, SIGN_3, SIGN_6D, SIGN_3])
SIGN_FORECAST = torch.cat([SIGN_6D, SIGN_3])
# NeMo-22 joints with left and right swapped (SMPL order).
JOINT_MIRROR = [0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20]
# Inputs: head, left hand, right hand, left hand in head space, right hand in head space.
INPUT_MIRROR = [0, 2, 1, 4, 3]
IDENTITY_6D = torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
MAX_RUN_FRAMES = 120


def mirror(batch: dict, which: torch.Tensor) -> dict:
    """Reflect the windows where `which` [B] is true; the rest are returned unchanged."""
    out = dict(batch)

    def pick(key, mirrored):
        shape = (-1,) + (1,) * (batch[key].dim() - 1)
        out[key] = torch.where(which.view(shape), mirrored, batch[key])

    pick("features", (batch["features"] * SIGN_FEATURES)[:, :, INPUT_MIRROR])
    pick("observed", batch["observed"][:, :, [1, 0]])
    pick("rot6d", (batch["rot6d"] * SIGN_6D)[:, :, JOINT_MIRROR])
    pick("root_m", batch["root_m"] * SIGN_3)
    pick("joints_world_m", (batch["joints_world_m"] * SIGN_3)[:, :, JOINT_MIRROR])
    pick("heading_yaw", -batch["heading_yaw"])
    pick("heading_origin_m", batch["heading_origin_m"] * SIGN_3)
    pick("hands_next", (batch["hands_next"] * SIGN_FORECAST)[:, :, [1, 0]])
    return out


def random_visibility(rng: np.random.Generator, frames: int) -> np.ndarray:
    """Alternating hidden/visible runs with log-uniform lengths in [1, MAX_RUN_FRAMES]."""
    seen = np.zeros(frames, dtype=bool)
    state = bool(rng.random() < 0.5)
    t = 0
    while t < frames:
        run = int(np.exp(rng.uniform(0.0, np.log(MAX_RUN_FRAMES + 1))))
        seen[t : t + run] = state
        t += max(1, run)
        state = not state
    return seen


def mc_hands(mc: torch.Tensor) -> torch.Tensor:
    """A window's MC features [B, T, 5, 18] -> each hand's [B, T, 2, 2, 18], world then head space."""
    return torch.stack([torch.stack([mc[:, :, 1], mc[:, :, 3]], 2), torch.stack([mc[:, :, 2], mc[:, :, 4]], 2)], 2)


def drop_hands(batch: dict, mc_hands: torch.Tensor, rng: np.random.Generator, dropout: float) -> dict:
    """New visibility patterns for hands of HT windows (the first `n_ht`), see the module doc.

    `mc_hands` [B, T, 2, 2, 18]: each hand's always-tracked features, world then head space.
    """
    out = dict(batch)
    features = batch["features"].clone()
    observed = batch["observed"].clone()
    frames = features.shape[1]
    for b in range(batch["n_ht"]):
        for hand in range(2):
            if rng.random() >= dropout:
                continue
            seen = torch.from_numpy(random_visibility(rng, frames))
            back = seen.clone()
            back[1:] &= ~seen[:-1]
            back[0] = False  # at the window's first frame the hand's past is the clip's
            for slot in (1 + hand, 3 + hand):
                f = mc_hands[b, :, hand, 0 if slot < 3 else 1].clone()
                f[back, 9:15] = IDENTITY_6D
                f[back, 15:18] = 0.0
                features[b, :, slot] = torch.where(seen[:, None], f, torch.zeros_like(f))
            observed[b, :, hand] = seen
    out["features"], out["observed"] = features, observed
    return out


@dataclass
class Augment:
    """What `WindowSampler.batch` applies to training windows (never to validation)."""

    mirror_probability: float = 0.5
    hand_dropout: float = 0.5

    def apply(self, batch: dict, rng: np.random.Generator) -> dict:
        # Drop-outs first (they read the unmirrored MC features), then mirror the whole window.
        if self.hand_dropout > 0:
            batch = drop_hands(batch, mc_hands(batch["mc_features"]), rng, self.hand_dropout)
        if self.mirror_probability > 0:
            which = torch.from_numpy(rng.random(batch["features"].shape[0]) < self.mirror_probability)
            batch = mirror(batch, which)
        return batch
