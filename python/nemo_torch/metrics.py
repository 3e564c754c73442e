"""Evaluation metrics as AvatarPoser and AGRoL compute them; nemo's Rust `nemo eval` computes
the same, key for key.

Per sequence first, then the mean over sequences:
- MPJRE [deg]: mean absolute difference of axis-angle components over the 21 non-root joints'
  local rotations, each difference wrapped to [-pi, pi].
- MPJPE [cm]: mean joint L2 error over the 22 joints, world frame.
- MPJVE [cm/s]: L2 error of finite-difference velocities (x fps).
- Jitter [10^2 m/s^3]: mean norm of the prediction's third difference x fps^3.
- Per body part (SMPL indices): upper, lower, head & hands MPJPE and MPJVE.
"""

import math

import numpy as np

UPPER = [3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21]
LOWER = [0, 1, 2, 4, 5, 7, 8, 10, 11]
HEAD_AND_HANDS = [15, 20, 21]

KEYS = ["mpjre_deg", "mpjpe_cm", "mpjve_cm_s", "jitter_1e2_m_s3", "upper_mpjpe_cm", "lower_mpjpe_cm", "hh_mpjpe_cm",
        "upper_mpjve_cm_s", "lower_mpjve_cm_s", "hh_mpjve_cm_s"]


def sequence_metrics(pred_aa: np.ndarray, gt_aa: np.ndarray, pred_p: np.ndarray, gt_p: np.ndarray, fps: float) -> dict:
    """One sequence. pred_aa/gt_aa [T, 22, 3] local axis-angle; pred_p/gt_p [T, 22, 3] world metres."""
    d = pred_aa[:, 1:] - gt_aa[:, 1:]
    d = (d + math.pi) % (2 * math.pi) - math.pi
    err = np.linalg.norm(pred_p - gt_p, axis=-1)  # [T, 22]
    v_pred = np.diff(pred_p, axis=0) * fps
    v_gt = np.diff(gt_p, axis=0) * fps
    verr = np.linalg.norm(v_pred - v_gt, axis=-1)  # [T-1, 22]
    jerk = (pred_p[3:] - 3 * pred_p[2:-1] + 3 * pred_p[1:-2] - pred_p[:-3]) * fps**3
    out = {
        "mpjre_deg": float(np.degrees(np.abs(d)).mean()),
        "mpjpe_cm": float(err.mean() * 100),
        "mpjve_cm_s": float(verr.mean() * 100) if len(verr) else 0.0,
        "jitter_1e2_m_s3": float(np.linalg.norm(jerk, axis=-1).mean() / 100) if len(jerk) else 0.0,
    }
    for name, idx in [("upper", UPPER), ("lower", LOWER), ("hh", HEAD_AND_HANDS)]:
        out[f"{name}_mpjpe_cm"] = float(err[:, idx].mean() * 100)
        out[f"{name}_mpjve_cm_s"] = float(verr[:, idx].mean() * 100) if len(verr) else 0.0
    return out


def mean_over_sequences(per_sequence: list[dict], frames: int) -> dict:
    out = {k: float(np.mean([m[k] for m in per_sequence])) for k in KEYS}
    out["frames"] = int(frames)
    out["clips"] = len(per_sequence)
    return out


def markdown_table(rows: dict[str, dict]) -> str:
    """rows: label -> metrics. The paper's Table 1 columns plus MPJRE and jitter."""
    head = "| model | MPJRE ° | MPJPE cm | MPJVE cm/s | Jitter 10² m/s³ | upper MPJPE | lower MPJPE | head&hands MPJPE | upper MPJVE | lower MPJVE | head&hands MPJVE |"
    lines = [head, "|" + "---|" * 11]
    for label, m in rows.items():
        lines.append(f"| {label} | " + " | ".join(f"{m[k]:.2f}" for k in KEYS) + " |")
    return "\n".join(lines)
