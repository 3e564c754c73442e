"""AvatarPoser (Jiang et al., ECCV 2022), the usual baseline, on nemo's inputs.

Input per frame: 54 values grouped by feature, each group ordered head, left wrist, right
wrist: [0:18] rotation 6D, [18:36] rotational velocity 6D, [36:45] positions, [45:54]
per-frame position differences (not x fps). nemo feeds it the same heading-frame signals
the HMD-NeMo model sees (hidden hands are zeros under HT). Network: Linear 54->256, a
3-layer transformer encoder (8 heads, PyTorch defaults: feed-forward 2048, dropout 0.1,
post-norm, ReLU), no positional encoding, the last frame's token read out; heads for the
root orientation (6D) and 21 local joint rotations (6D). Root translation is not predicted:
it is whatever puts the predicted head on the tracked head.
"""

import torch
from torch import nn

WINDOW = 40


def avatarposer_input(features: torch.Tensor, fps: float) -> torch.Tensor:
    """nemo features [..., 5, 18] -> AvatarPoser's 54 values [..., 54]."""
    f = features[..., 0:3, :]
    return torch.cat(
        [f[..., 0:6].flatten(-2), f[..., 9:15].flatten(-2), f[..., 6:9].flatten(-2), (f[..., 15:18] / fps).flatten(-2)], dim=-1
    )


class AvatarPoser(nn.Module):
    def __init__(self):
        super().__init__()
        self.linear_embedding = nn.Linear(54, 256)
        layer = nn.TransformerEncoderLayer(256, nhead=8, batch_first=True)
        self.transformer_encoder = nn.TransformerEncoder(layer, num_layers=3, enable_nested_tensor=False)
        self.root_orientation = nn.Sequential(nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, 6))
        self.joint_rotation_decoder = nn.Sequential(nn.Linear(256, 256), nn.ReLU(), nn.Linear(256, 126))

    def forward(self, window: torch.Tensor) -> torch.Tensor:
        """window [B, W, 54] -> rotations 6D of the window's last frame [B, 22, 6] (root first)."""
        x = self.transformer_encoder(self.linear_embedding(window))[:, -1]
        return torch.cat([self.root_orientation(x), self.joint_rotation_decoder(x)], dim=-1).unflatten(-1, (22, 6))
