"""HMD-NeMo (Aliakbarian et al., ICCV 2023) as its supplementary describes it, plus the decoder
nemo chose (DESIGN.md, "Decoder and losses").

Parameter names are the Rust loader's contract; every module uses PyTorch's own layouts:
`nn.Linear` weights [out, in]; `nn.GRUCell` gates r, z, n stacked in `weight_ih` [3*256, 128];
the encoder layers carry `nn.TransformerEncoderLayer`'s names (fused `self_attn.in_proj_weight`
[3*256, 256], post-norm, ReLU), so a state_dict of `nn.TransformerEncoderLayer` loads into them.

The forward pass stacks the five per-input MLPs and GRUs into batched matrix products and
computes attention over five tokens directly: the same function, fewer and larger kernels.
"""

import math
from typing import NamedTuple

import torch
from torch import nn
import torch.nn.functional as F

INPUTS = 5  # head, left hand, right hand, left hand in head space, right hand in head space
FEATURES = 18  # rot 6D, position 3, rotational velocity 6D, positional velocity 3
EMBED = 128
HIDDEN = 256
JOINTS = 22
HAND_SLOTS = ((1, 3), (2, 4))  # input slots each hand's token replaces while it is hidden
FEATURE_SPLITS = ((0, 6), (6, 9), (9, 15), (15, 18))
LEAKY = 0.01


class SignalEmbedding(nn.Module):
    """Four shallow MLPs (Linear + LeakyReLU to 32) over one 6-DoF input's feature groups."""

    def __init__(self):
        super().__init__()
        self.rot = nn.Linear(6, 32)
        self.pos = nn.Linear(3, 32)
        self.rot_vel = nn.Linear(6, 32)
        self.pos_vel = nn.Linear(3, 32)

    def parts(self):
        return (self.rot, self.pos, self.rot_vel, self.pos_vel)


class SelfAttention(nn.Module):
    """`nn.MultiheadAttention`'s parameters (fused in_proj, out_proj) for 5-token self-attention."""

    def __init__(self, d: int, heads: int):
        super().__init__()
        self.heads = heads
        self.in_proj_weight = nn.Parameter(torch.empty(3 * d, d))
        self.in_proj_bias = nn.Parameter(torch.zeros(3 * d))
        self.out_proj = nn.Linear(d, d)
        nn.init.xavier_uniform_(self.in_proj_weight)
        nn.init.zeros_(self.out_proj.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, s, d = x.shape
        h = self.heads
        qkv = F.linear(x, self.in_proj_weight, self.in_proj_bias).view(n, s, 3, h, d // h)
        q, k, v = qkv.permute(2, 0, 3, 1, 4).unbind(0)  # [n, h, s, d/h]
        scores = (q @ k.transpose(-1, -2)) * (1.0 / math.sqrt(d // h))
        out = (scores.softmax(-1) @ v).transpose(1, 2).reshape(n, s, d)
        return self.out_proj(out)


class EncoderLayer(nn.Module):
    """`nn.TransformerEncoderLayer(d, heads, ff, dropout=0, activation=relu, norm_first=False)`."""

    def __init__(self, d: int = HIDDEN, heads: int = 4, ff: int = 512):
        super().__init__()
        self.self_attn = SelfAttention(d, heads)
        self.linear1 = nn.Linear(d, ff)
        self.linear2 = nn.Linear(ff, d)
        self.norm1 = nn.LayerNorm(d)
        self.norm2 = nn.LayerNorm(d)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.norm1(x + self.self_attn(x))
        return self.norm2(x + self.linear2(F.relu(self.linear1(x))))


class Encoder(nn.Module):
    def __init__(self, layers: int = 4):
        super().__init__()
        self.layers = nn.ModuleList(EncoderLayer() for _ in range(layers))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers:
            x = layer(x)
        return x


class Tamt(nn.Module):
    """Temporally adaptable mask token of one hand: base MLP of [head, hand] representations at t,
    `to_token` (the hand's embedding at t+1 while hidden) and `forecaster` (its rot 6D + position at t+1)."""

    def __init__(self):
        super().__init__()
        self.base = nn.Sequential(nn.Linear(2 * HIDDEN, 256), nn.LeakyReLU(LEAKY), nn.Linear(256, 256), nn.LeakyReLU(LEAKY))
        self.to_token = nn.Sequential(nn.Linear(256, EMBED), nn.LeakyReLU(LEAKY))
        self.forecaster = nn.Sequential(nn.Linear(256, 256), nn.LeakyReLU(LEAKY), nn.Linear(256, 9))
        self.initial_token = nn.Parameter(torch.randn(EMBED) * 0.02)

    def forward(self, head: torch.Tensor, hand: torch.Tensor):
        b = self.base(torch.cat([head, hand], dim=-1))
        return self.to_token(b), self.forecaster(b)


class HmdNemo(nn.Module):
    def __init__(self):
        super().__init__()
        self.embed = nn.ModuleList(SignalEmbedding() for _ in range(INPUTS))
        self.init_hidden = nn.ModuleList(nn.Linear(EMBED, HIDDEN) for _ in range(INPUTS))
        self.gru = nn.ModuleList(nn.GRUCell(EMBED, HIDDEN) for _ in range(INPUTS))
        self.encoder = Encoder()
        self.tamt = nn.ModuleList(Tamt() for _ in range(2))
        self.decoder = nn.Sequential(nn.Linear(INPUTS * HIDDEN, 512), nn.LeakyReLU(LEAKY), nn.Linear(512, JOINTS * 6 + 3))
        init_decoder_at_identity(self.decoder[-1])

    # -- the pieces, batched over the five inputs -------------------------------------------------

    def embed_all(self, features: torch.Tensor) -> torch.Tensor:
        """[..., 5, 18] -> [..., 5, 128]."""
        parts = []
        for k, (lo, hi) in enumerate(FEATURE_SPLITS):
            w = torch.stack([e.parts()[k].weight for e in self.embed])  # [5, 32, n]
            b = torch.stack([e.parts()[k].bias for e in self.embed])  # [5, 32]
            parts.append(F.leaky_relu(torch.einsum("...in,ion->...io", features[..., lo:hi], w) + b, LEAKY))
        return torch.cat(parts, dim=-1)

    def initial_hidden(self, head_embedding: torch.Tensor) -> torch.Tensor:
        """Head embedding at t=0 [B, 128] -> hidden states [5, B, 256]."""
        w = torch.stack([l.weight for l in self.init_hidden])
        b = torch.stack([l.bias for l in self.init_hidden])
        return torch.tanh(torch.einsum("bn,ion->ibo", head_embedding, w) + b[:, None, :])

    def gru_weights(self):
        return (
            torch.stack([g.weight_ih for g in self.gru]).transpose(1, 2),  # [5, 128, 768]
            torch.stack([g.weight_hh for g in self.gru]).transpose(1, 2),  # [5, 256, 768]
            torch.stack([g.bias_ih for g in self.gru])[:, None, :],
            torch.stack([g.bias_hh for g in self.gru])[:, None, :],
        )

    @staticmethod
    def gru_step(x: torch.Tensor, h: torch.Tensor, weights) -> torch.Tensor:
        """GRUCell on all five inputs: x [5, B, 128], h [5, B, 256]."""
        w_ih, w_hh, b_ih, b_hh = weights
        gi = torch.baddbmm(b_ih, x, w_ih)
        gh = torch.baddbmm(b_hh, h, w_hh)
        i_r, i_z, i_n = gi.chunk(3, dim=-1)
        h_r, h_z, h_n = gh.chunk(3, dim=-1)
        r = torch.sigmoid(i_r + h_r)
        z = torch.sigmoid(i_z + h_z)
        n = torch.tanh(i_n + r * h_n)
        return (1 - z) * n + z * h

    def decode(self, tokens: torch.Tensor):
        """Transformer outputs [..., 5, 256] -> rot 6D [..., 22, 6], root [..., 3] (heading frame)."""
        out = self.decoder(tokens.flatten(-2))
        return out[..., : JOINTS * 6].unflatten(-1, (JOINTS, 6)), out[..., JOINTS * 6 :]

    def tamt_all(self, tokens: torch.Tensor):
        """[..., 5, 256] -> next tokens [..., 2, 128], forecasts [..., 2, 9]."""
        outs = [t(tokens[..., 0, :], tokens[..., hand, :]) for t, hand in zip(self.tamt, (1, 2))]
        return torch.stack([o[0] for o in outs], -2), torch.stack([o[1] for o in outs], -2)

    # -- whole windows ----------------------------------------------------------------------------

    def forward(self, features: torch.Tensor, observed: torch.Tensor, state: "CarriedState | None" = None) -> dict:
        """features [B, T, 5, 18], observed [B, T, 2] (bool) -> rot6d, root_m, forecast [B, T, 2, 9],
        and `state`, what a window that continues this one starts from (`CarriedState`).

        Causal: output t depends on inputs 0..t only. A hidden hand's features are never read.
        Without `state` (or where its `fresh` is true) a window starts as a stream does at its
        first frame; with it, where the previous window of the same stream left off, so two
        consecutive windows give what one window over both gives.
        """
        emb = self.embed_all(features)
        h0, pending0 = self.start_state(emb[:, 0, 0], state)
        if bool(observed.all()):
            tokens, h = self._run_all_observed(emb, h0)
            next_tokens, forecast = self.tamt_all(tokens)
            pending = next_tokens[:, -1]
        else:
            tokens, forecast, h, pending = self._run_recurrent(emb, observed, h0, pending0)
        rot6d, root = self.decode(tokens)
        return {"rot6d": rot6d, "root_m": root, "forecast": forecast, "tokens": tokens,
                "state": CarriedState(h, pending, torch.zeros(h.shape[1], dtype=torch.bool, device=h.device))}

    def start_state(self, head_embedding: torch.Tensor, state: "CarriedState | None"):
        """Hidden states [5, B, 256] and pending hand tokens [B, 2, 128] a window starts from."""
        b = head_embedding.shape[0]
        h = self.initial_hidden(head_embedding)
        pending = torch.stack([m.initial_token for m in self.tamt])[None].expand(b, 2, EMBED)
        if state is None:
            return h, pending
        fresh = state.fresh.to(h.device)
        return (torch.where(fresh[None, :, None], h, state.hidden),
                torch.where(fresh[:, None, None], pending, state.pending))

    def _run_all_observed(self, emb: torch.Tensor, h: torch.Tensor):
        # Without hidden hands nothing feeds back from the transformer into the GRUs: run the
        # GRUs through time, then the transformer over every frame at once.
        b, t = emb.shape[:2]
        weights = self.gru_weights()
        x = emb.permute(1, 2, 0, 3)  # [T, 5, B, 128]
        states = []
        for k in range(t):
            h = self.gru_step(x[k], h, weights)
            states.append(h)
        hs = torch.stack(states).permute(2, 0, 1, 3)  # [B, T, 5, 256]
        return self.encoder(hs.reshape(b * t, INPUTS, HIDDEN)).view(b, t, INPUTS, HIDDEN), h

    def _run_recurrent(self, emb: torch.Tensor, observed: torch.Tensor, h: torch.Tensor, pending: torch.Tensor):
        t = emb.shape[1]
        weights = self.gru_weights()
        tokens_out, forecasts = [], []
        for k in range(t):
            x = substitute_hidden(emb[:, k], observed[:, k], pending)
            h = self.gru_step(x.transpose(0, 1), h, weights)
            tokens = self.encoder(h.transpose(0, 1))
            pending, forecast = self.tamt_all(tokens)
            tokens_out.append(tokens)
            forecasts.append(forecast)
        return torch.stack(tokens_out, 1), torch.stack(forecasts, 1), h, pending


class CarriedState(NamedTuple):
    """Where a stream's window left off: the five GRUs' hidden states `hidden` [5, B, 256], each
    hand's pending token `pending` [B, 2, 128] (what the hand's slots take on the next frame if
    it is hidden there), and `fresh` [B] (bool): streams that start anew at the next window
    (their state is then the initial one, as at a stream's first frame, and these values are
    ignored). Training with it (`train.py --carry-state`, `lanes.py`) is truncated
    back-propagation through time: the state is carried, its gradient stops at the window."""

    hidden: torch.Tensor
    pending: torch.Tensor
    fresh: torch.Tensor

    def detach(self) -> "CarriedState":
        return CarriedState(self.hidden.detach(), self.pending.detach(), self.fresh)


def init_decoder_at_identity(last: nn.Linear, weight_scale: float = 0.1):
    """Start every joint at the identity rotation, its 6D columns of unit length.

    With PyTorch's default init the 6D outputs start near zero, where Gram-Schmidt's
    gradient grows as 1/|column|: the FK position and velocity losses then dominate the L1 on
    rotations and can settle a joint on a flipped first column (the 1,000-step run of the
    nemo-v0 weights, 2026-12-12, did so for the left hip, left knee, spine2 and spine3:
    140-167 degrees off while the joint positions stayed right). Starting at unit columns keeps
    Gram-Schmidt well conditioned from the first step.
    """
    with torch.no_grad():
        last.weight.mul_(weight_scale)
        last.bias.zero_()
        last.bias[: JOINTS * 6].copy_(torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]).repeat(JOINTS))


def substitute_hidden(emb: torch.Tensor, observed: torch.Tensor, pending: torch.Tensor) -> torch.Tensor:
    """emb [B, 5, 128]; a hidden hand's two slots take its pending token [B, 2, 128]."""
    slots = [emb[:, 0]]
    for slot in range(1, INPUTS):
        hand = 0 if slot in HAND_SLOTS[0] else 1
        slots.append(torch.where(observed[:, hand, None], emb[:, slot], pending[:, hand]))
    return torch.stack(slots, 1)


class Session:
    """One frame at a time, as the Rust `Session::step` runs it (for fixtures and checks)."""

    def __init__(self, model: HmdNemo):
        self.model = model
        self.h = None
        self.pending = None

    @torch.no_grad()
    def step(self, features: torch.Tensor, observed: torch.Tensor) -> dict:
        """features [5, 18], observed [2] (bool)."""
        m = self.model
        emb = m.embed_all(features[None])  # [1, 5, 128]
        if self.h is None:
            self.h = m.initial_hidden(emb[:, 0])
            self.pending = torch.stack([t.initial_token for t in m.tamt])[None]
        x = substitute_hidden(emb, observed[None], self.pending)
        self.h = m.gru_step(x.transpose(0, 1), self.h, m.gru_weights())
        tokens = m.encoder(self.h.transpose(0, 1))
        self.pending, forecast = m.tamt_all(tokens)
        rot6d, root = m.decode(tokens)
        return {"embedding": emb[0], "gru_input": x[0], "hidden": self.h[:, 0], "tokens": tokens[0], "rot6d": rot6d[0], "root_m": root[0], "forecast": forecast[0], "next_token": self.pending[0]}
