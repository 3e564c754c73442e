"""The torch twin of nemo-fit's energy: its fixture format round-trips."""

import torch

from nemo_torch.fit_energy import PARAMETER_COUNT, energy, frame_from_json, frame_to_json, rest_offsets_m, synthetic_frame


def test_a_fixture_frame_round_trips_through_json():
    torch.set_default_dtype(torch.float64)
    try:
        frame = synthetic_frame(5.3, rest_offsets_m(), ("l2", "robust"), anchor_arm=1)
        back = frame_from_json(frame_to_json(frame))
        x = 0.05 * torch.ones(PARAMETER_COUNT)
        assert float(energy(x, back)) == float(energy(x, frame))
    finally:
        torch.set_default_dtype(torch.float32)
