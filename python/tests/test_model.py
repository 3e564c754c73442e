"""The model's layers against PyTorch's own, its masking and causality, and that it can learn."""

import torch
from torch import nn

from nemo_torch.model import EncoderLayer, HmdNemo, Session, substitute_hidden

torch.manual_seed(0)


def test_shapes_and_parameter_count():
    m = HmdNemo()
    out = m(torch.randn(3, 7, 5, 18), torch.rand(3, 7, 2) > 0.5)
    assert out["rot6d"].shape == (3, 7, 22, 6)
    assert out["root_m"].shape == (3, 7, 3)
    assert out["forecast"].shape == (3, 7, 2, 9)
    assert sum(p.numel() for p in m.parameters()) == 5_080_921


def test_encoder_layer_is_torch_transformer_encoder_layer():
    ours = EncoderLayer()
    ref = nn.TransformerEncoderLayer(256, 4, 512, dropout=0.0, batch_first=True)
    ref.load_state_dict(ours.state_dict())  # same names, same shapes
    ref.eval()
    x = torch.randn(11, 5, 256)
    assert torch.allclose(ours(x), ref(x), atol=1e-5)


def test_batched_gru_is_torch_gru_cell():
    m = HmdNemo()
    x, h = torch.randn(5, 4, 128), torch.randn(5, 4, 256)
    ours = m.gru_step(x, h, m.gru_weights())
    for i, cell in enumerate(m.gru):
        assert torch.allclose(ours[i], cell(x[i], h[i]), atol=1e-6)


def test_batched_embedding_is_the_per_input_linears():
    m = HmdNemo()
    f = torch.randn(2, 5, 18)
    ours = m.embed_all(f)
    for i, e in enumerate(m.embed):
        ref = torch.cat([nn.functional.leaky_relu(l(f[:, i, lo:hi]), 0.01) for l, (lo, hi) in zip(e.parts(), [(0, 6), (6, 9), (9, 15), (15, 18)])], -1)
        assert torch.allclose(ours[:, i], ref, atol=1e-6)


def test_a_hidden_hands_features_change_nothing():
    m = HmdNemo().eval()
    f = torch.randn(2, 12, 5, 18)
    obs = torch.ones(2, 12, 2, dtype=torch.bool)
    obs[:, 3:9, 0] = False  # left hand hidden for six frames
    obs[1, :, 1] = False  # right hand of clip 1 never seen
    perturbed = f.clone()
    perturbed[:, 3:9, [1, 3]] += 100.0 * torch.randn(2, 6, 2, 18)
    perturbed[1, :, [2, 4]] = torch.randn(12, 2, 18)
    with torch.no_grad():
        a, b = m(f, obs), m(perturbed, obs)
    assert torch.equal(a["rot6d"], b["rot6d"]) and torch.equal(a["root_m"], b["root_m"])
    # ...while the same perturbation of an observed hand does change the output.
    with torch.no_grad():
        c = m(perturbed, torch.ones_like(obs))
    assert not torch.allclose(a["rot6d"], c["rot6d"])


def test_causal_and_streaming_equals_the_window():
    m = HmdNemo().eval()
    f = torch.randn(1, 9, 5, 18)
    obs = torch.rand(1, 9, 2) > 0.4
    obs[0, 0] = torch.tensor([False, True])
    with torch.no_grad():
        whole = m(f, obs)
        prefix = m(f[:, :5], obs[:, :5])
    assert torch.allclose(whole["rot6d"][:, :5], prefix["rot6d"], atol=1e-5), "output t uses inputs 0..t only"
    s = Session(m)
    for t in range(9):
        step = s.step(f[0, t], obs[0, t])
        assert torch.allclose(step["rot6d"], whole["rot6d"][0, t], atol=1e-5)


def test_all_observed_fast_path_equals_the_recurrent_path():
    m = HmdNemo().eval()
    f = torch.randn(2, 6, 5, 18)
    obs = torch.ones(2, 6, 2, dtype=torch.bool)
    with torch.no_grad():
        fast = m(f, obs)
        emb = m.embed_all(f)
        tokens, forecast, h, pending = m._run_recurrent(emb, obs, *m.start_state(emb[:, 0, 0], None))
    assert torch.allclose(fast["tokens"], tokens, atol=1e-5)
    assert torch.allclose(fast["forecast"], forecast, atol=1e-5)
    assert torch.allclose(fast["state"].hidden, h, atol=1e-5)
    assert torch.allclose(fast["state"].pending, pending, atol=1e-5)


def test_substitute_hidden_uses_the_token_for_both_of_a_hands_slots():
    emb = torch.randn(1, 5, 128)
    pending = torch.randn(1, 2, 128)
    x = substitute_hidden(emb, torch.tensor([[False, True]]), pending)
    assert torch.equal(x[0, 1], pending[0, 0]) and torch.equal(x[0, 3], pending[0, 0])
    assert torch.equal(x[0, 2], emb[0, 2]) and torch.equal(x[0, 0], emb[0, 0])


def test_overfits_one_small_batch():
    # One thread: the test must not fight a training run (or pytest-xdist) for the cores.
    torch.set_num_threads(1)
    m = HmdNemo()
    f = torch.randn(2, 6, 5, 18)
    obs = torch.ones(2, 6, 2, dtype=torch.bool)
    target = torch.randn(2, 6, 22, 6) * 0.5
    opt = torch.optim.Adam(m.parameters(), lr=1e-3)
    decay = torch.optim.lr_scheduler.MultiStepLR(opt, milestones=[300], gamma=0.1)
    first = None
    for _ in range(400):
        loss = (m(f, obs)["rot6d"] - target).abs().mean()
        first = first if first is not None else float(loss.detach())
        opt.zero_grad()
        loss.backward()
        opt.step()
        decay.step()
    last = float(loss.detach())
    assert last < 0.02 * first, (first, last)


def test_a_fresh_model_starts_every_joint_near_the_identity_with_unit_6d_columns():
    # Why: near-zero 6D columns let the FK losses flip a joint's frame early in training (see
    # init_decoder_at_identity); this fails if the decoder goes back to PyTorch's default init.
    m = HmdNemo()
    rot6d = m(torch.randn(4, 6, 5, 18), torch.ones(4, 6, 2, dtype=torch.bool))["rot6d"]
    norms = torch.stack([rot6d[..., :3].norm(dim=-1), rot6d[..., 3:].norm(dim=-1)])
    assert (norms - 1).abs().max() < 0.35
    identity = torch.tensor([1.0, 0, 0, 0, 1, 0])
    assert (rot6d - identity).abs().max() < 0.5
