"""Metrics on cases small enough to compute by hand."""

import math

import numpy as np
import pytest

from nemo_torch.metrics import KEYS, mean_over_sequences, sequence_metrics


def still(t=5):
    return np.zeros((t, 22, 3)), np.zeros((t, 22, 3))


def test_perfect_prediction_scores_zero():
    aa, p = still()
    m = sequence_metrics(aa, aa, p, p, 60.0)
    assert all(m[k] == 0.0 for k in KEYS)


def test_mpjpe_of_a_constant_offset():
    aa, p = still()
    q = p.copy()
    q[..., 0] += 0.03  # every joint 3 cm off, all the time
    m = sequence_metrics(aa, aa, q, p, 60.0)
    assert m["mpjpe_cm"] == pytest.approx(3.0)
    assert m["mpjve_cm_s"] == pytest.approx(0.0)
    assert m["upper_mpjpe_cm"] == pytest.approx(3.0) and m["hh_mpjpe_cm"] == pytest.approx(3.0)


def test_mpjve_and_jitter_of_one_joint_moving():
    aa, p = still(6)
    q = p.copy()
    q[:, 20, 1] = np.arange(6) * 0.01  # left wrist rises 1 cm per frame
    m = sequence_metrics(aa, aa, q, p, 60.0)
    assert m["mpjve_cm_s"] == pytest.approx(60.0 / 22)  # 60 cm/s on one joint of 22
    assert m["hh_mpjve_cm_s"] == pytest.approx(20.0)
    assert m["jitter_1e2_m_s3"] == pytest.approx(0.0, abs=1e-6)  # constant velocity
    q[3, 20, 1] += 0.001  # a 1 mm bump: third differences of +-1 mm, -3, +3
    m = sequence_metrics(aa, aa, q, p, 60.0)
    jerks = np.abs(np.array([1, -3, 3])) * 0.001 * 60**3  # frames 3..5 see 1, -3, 3 (x1 mm)
    assert m["jitter_1e2_m_s3"] == pytest.approx(jerks.sum() / 3 / 22 / 100)


def test_mpjre_wraps_and_skips_the_root():
    aa, p = still(2)
    pred = aa.copy()
    pred[:, 0] = 1.0  # the root is not counted
    pred[:, 5, 2] = math.pi - 0.01
    gt = aa.copy()
    gt[:, 5, 2] = -math.pi + 0.01  # 0.02 rad apart across the wrap
    m = sequence_metrics(pred, gt, p, p, 60.0)
    assert m["mpjre_deg"] == pytest.approx(math.degrees(0.02) / (21 * 3), rel=1e-4)


def test_mean_is_over_sequences_not_frames():
    a = {k: 1.0 for k in KEYS}
    b = {k: 3.0 for k in KEYS}
    m = mean_over_sequences([a, b], frames=1000)
    assert m["mpjpe_cm"] == 2.0 and m["clips"] == 2 and m["frames"] == 1000
