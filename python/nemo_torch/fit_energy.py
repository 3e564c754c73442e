"""The fitting energy of nemo-fit (`crates/nemo-fit/src/energy/`), written again in torch so
autograd checks the Rust analytic gradient and torch's L-BFGS gives the golden iterates.

x = 10 rotation increments (spine1, spine2, spine3, neck, collars, shoulders, elbows; each a
3-vector w mapped to the unit quaternion normalize(1, w/2)) then the root offset (3), float64.

E = scale * (w_head |p_head - t_head|^2 + sum_tracked psi(|p_wrist - t|^2)
    + l_pose sum |w_j|^2 + l_root |d|^2 + l_smooth_pose sum |w_j - w_j^-|^2 + l_smooth_root |d - d^-|^2)
with psi = w_hand * s (L2) or the paper's scaled Barron loss of sqrt(s).
"""

import math

import torch

FIT_JOINTS = [3, 6, 9, 12, 13, 14, 16, 17, 18, 19]
PARAMETER_COUNT = len(FIT_JOINTS) * 3 + 3
HEAD, LEFT_WRIST, RIGHT_WRIST = 15, 20, 21
ARM_JOINTS = [[16, 18, 20], [17, 19, 21]]
PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
# The paper's robust energy for hand tracking.
HMD_NEMO_HT = {"a": -10.0, "b": 2e-4, "c": 2e-3}
DEFAULT_WEIGHTS = {"scale": 400.0, "head": 25.0, "hand_l2": 25.0, "pose": 0.05, "root": 0.5, "smooth_pose": 0.05, "smooth_root": 0.5}


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack(
        [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw],
        -1,
    )


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * torch.cross(u, v, dim=-1)
    return v + w * t + torch.cross(u, t, dim=-1)


def increment(omega: torch.Tensor) -> torch.Tensor:
    half = omega * 0.5
    norm = torch.sqrt(1.0 + (half * half).sum(-1, keepdim=True))
    return torch.cat([1.0 / norm, half / norm], -1)


def scaled_barron(s: torch.Tensor, a: float, b: float, c: float) -> torch.Tensor:
    """b |a-2|/a (((R/c)^2/|a-2| + 1)^(a/2) - 1) with R^2 = s."""
    k = abs(a - 2.0)
    return b * k / a * ((s / (c * c) / k + 1.0) ** (a / 2.0) - 1.0)


def fk(x: torch.Tensor, frame: dict) -> torch.Tensor:
    local = [frame["local_wxyz"][j] for j in range(22)]
    for k, j in enumerate(FIT_JOINTS):
        local[j] = quat_mul(local[j], increment(x[3 * k : 3 * k + 3]))
    root = frame["root_m"] + x[3 * len(FIT_JOINTS) :]
    world_r, world_p = [local[0]], [root]
    for j in range(1, 22):
        p = PARENTS[j]
        world_r.append(quat_mul(world_r[p], local[j]))
        world_p.append(world_p[p] + quat_rotate(world_r[p], frame["offsets_m"][j]))
    return torch.stack(world_p)


def energy(x: torch.Tensor, frame: dict) -> torch.Tensor:
    w = frame["weights"]
    p = fk(x, frame)
    r = p[HEAD] - frame["head_m"]
    cost = w["head"] * (r * r).sum()
    for wrist, hand in zip([LEFT_WRIST, RIGHT_WRIST], frame["hands"]):
        if hand is None:
            continue
        r = p[wrist] - hand["target_m"]
        s = (r * r).sum()
        cost = cost + (w["hand_l2"] * s if hand["loss"] == "l2" else scaled_barron(s, **hand["robust"]))
    for arm, anchor in zip(ARM_JOINTS, frame.get("arm_anchors", [None, None])):
        if anchor is None:
            continue
        for j, target in zip(arm, anchor["positions_m"]):
            r = p[j] - target
            cost = cost + anchor["weight"] * (r * r).sum()
    n_rot = 3 * len(FIT_JOINTS)
    cost = cost + w["pose"] * (x[:n_rot] ** 2).sum() + w["root"] * (x[n_rot:] ** 2).sum()
    if frame.get("previous") is not None:
        d = x - frame["previous"]
        cost = cost + w["smooth_pose"] * (d[:n_rot] ** 2).sum() + w["smooth_root"] * (d[n_rot:] ** 2).sum()
    return cost * w["scale"]


def synthetic_frame(seed: float, offsets_m: list, hand_losses=("l2", "robust"), with_previous=True, anchor_arm=None) -> dict:
    """A bent, turned body with targets a few centimetres off its head and hands (the Rust
    unit tests' problem, in float64)."""
    g = torch.Generator().manual_seed(int(seed * 1000))
    axis = torch.nn.functional.normalize(torch.randn(22, 3, generator=g, dtype=torch.float64), dim=-1)
    angle = 0.4 * torch.rand(22, 1, generator=g, dtype=torch.float64)
    local = torch.cat([torch.cos(angle / 2), axis * torch.sin(angle / 2)], -1)
    frame = {
        "local_wxyz": local,
        "root_m": torch.tensor([0.4, 0.85, -1.2], dtype=torch.float64),
        "offsets_m": torch.tensor(offsets_m, dtype=torch.float64),
        "weights": dict(DEFAULT_WEIGHTS),
    }
    p = fk(torch.zeros(PARAMETER_COUNT, dtype=torch.float64), frame)
    off = lambda k: torch.tensor([0.02 * math.sin(k + seed), -0.015, 0.03 * math.cos(2 * k)], dtype=torch.float64)
    frame["head_m"] = p[HEAD] + off(1.0)
    frame["hands"] = []
    for wrist, loss, k in zip([LEFT_WRIST, RIGHT_WRIST], hand_losses, [2.0, 3.0]):
        if loss is None:
            frame["hands"].append(None)
            continue
        # A robust hand starts within its quadratic basin (millimetres): far away it is flat.
        scale = 1.0 if loss == "l2" else 0.1
        frame["hands"].append({"target_m": p[wrist] + off(k) * scale, "loss": loss, "robust": dict(HMD_NEMO_HT)})
    frame["arm_anchors"] = [None, None]
    if anchor_arm is not None:
        frame["arm_anchors"][anchor_arm] = {"positions_m": [p[j] + off(4.0) for j in ARM_JOINTS[anchor_arm]], "weight": 12.0}
    frame["previous"] = 0.01 * torch.randn(PARAMETER_COUNT, generator=g, dtype=torch.float64) if with_previous else None
    return frame


def frame_to_json(frame: dict) -> dict:
    """The frame's inputs as plain lists, as the Rust golden test reads them."""
    return {
        "local_wxyz": frame["local_wxyz"].tolist(),
        "root_m": frame["root_m"].tolist(),
        "offsets_m": frame["offsets_m"].tolist(),
        "weights": frame["weights"],
        "head_m": frame["head_m"].tolist(),
        "hands": [None if h is None else {"target_m": h["target_m"].tolist(), "loss": h["loss"], "robust": h["robust"]} for h in frame["hands"]],
        "previous": None if frame["previous"] is None else frame["previous"].tolist(),
        "arm_anchors": [None if a is None else {"positions_m": [t.tolist() for t in a["positions_m"]], "weight": a["weight"]} for a in frame["arm_anchors"]],
    }


def frame_from_json(f: dict) -> dict:
    """The inverse of `frame_to_json`: a fixture frame as `energy` takes it (float64 tensors)."""

    def t(a):
        return torch.tensor(a, dtype=torch.float64)

    return {
        "local_wxyz": t(f["local_wxyz"]), "root_m": t(f["root_m"]), "offsets_m": t(f["offsets_m"]),
        "weights": f["weights"], "head_m": t(f["head_m"]),
        "hands": [None if h is None else {**h, "target_m": t(h["target_m"])} for h in f["hands"]],
        "previous": None if f["previous"] is None else t(f["previous"]),
        "arm_anchors": [
            None if a is None else {"positions_m": [t(p) for p in a["positions_m"]], "weight": a["weight"]}
            for a in f["arm_anchors"]
        ],
    }


def rest_offsets_m() -> list:
    """NeMo-22's offsets, read from their one definition (crates/nemo-core/src/skeleton.rs)."""
    import re
    from pathlib import Path

    src = (Path(__file__).resolve().parents[2] / "crates/nemo-core/src/skeleton.rs").read_text()
    body = src.split("pub const REST_OFFSETS_M")[1].split("= [", 1)[1].split("];")[0]
    rows = re.findall(r"\[\s*(-?[\d.]+),\s*(-?[\d.]+),\s*(-?[\d.]+)\s*\]", body)
    assert len(rows) == 22, f"expected 22 offsets, found {len(rows)}"
    return [[float(v) for v in r] for r in rows]


def torch_iterates(frame: dict, x0: torch.Tensor, max_iter: int, max_eval: int) -> list:
    """torch.optim.LBFGS (history 10, lr 1, strong Wolfe: the paper's settings) from x0: the point,
    cost, evaluation and iteration counts after each iteration k = 1..max_iter. A fresh optimiser
    run with max_iter = k and the same max_eval does exactly the first k iterations of a longer
    run (max_eval must be fixed: torch's line search gets max_eval minus the evaluations so far,
    and its default max_iter * 5 // 4 would change with k)."""
    out = []
    for k in range(1, max_iter + 1):
        x = x0.clone().requires_grad_(True)
        opt = torch.optim.LBFGS([x], lr=1.0, max_iter=k, max_eval=max_eval, history_size=10, line_search_fn="strong_wolfe")

        def closure():
            opt.zero_grad()
            e = energy(x, frame)
            e.backward()
            return e

        opt.step(closure)
        state = opt.state[opt._params[0]]
        with torch.no_grad():
            cost = float(energy(x, frame))
        out.append({"x": x.detach().tolist(), "cost": cost, "func_evals": state["func_evals"], "n_iter": state["n_iter"]})
    return out


def autograd_gradient(frame: dict, x: torch.Tensor) -> tuple[float, list]:
    x = x.clone().requires_grad_(True)
    e = energy(x, frame)
    e.backward()
    return e.item(), x.grad.tolist()


MAX_ITER, MAX_EVAL = 20, 25


def fixtures() -> dict:
    torch.set_default_dtype(torch.float64)
    offsets = rest_offsets_m()
    cases = {
        "l2_both_hands": synthetic_frame(0.3, offsets, ("l2", "l2")),
        "l2_left_robust_right": synthetic_frame(1.7, offsets, ("l2", "robust")),
        "robust_both_no_previous": synthetic_frame(2.9, offsets, ("robust", "robust"), with_previous=False),
        "left_hand_hidden": synthetic_frame(4.1, offsets, (None, "l2")),
        "right_hand_reentering_robust": synthetic_frame(5.3, offsets, ("l2", "robust"), anchor_arm=1),
    }
    g = torch.Generator().manual_seed(7)
    problems = []
    for name, frame in cases.items():
        x0 = torch.zeros(PARAMETER_COUNT)
        probes = [x0, 0.3 * torch.randn(PARAMETER_COUNT, generator=g), 0.05 * torch.randn(PARAMETER_COUNT, generator=g)]
        problems.append({
            "name": name,
            "frame": frame_to_json(frame),
            "x0": x0.tolist(),
            "gradients": [dict(zip(["cost", "gradient"], autograd_gradient(frame, p)), x=p.tolist()) for p in probes],
            "max_eval": MAX_EVAL,
            "iterates": torch_iterates(frame, x0, MAX_ITER, MAX_EVAL),
        })
    return {
        "format": "nemo-fit-energy-golden",
        "version": 1,
        "regenerate": "PYTHONPATH=python .venv/bin/python -m nemo_torch.fit_energy",
        "torch": torch.__version__,
        "problems": problems,
    }


def main():
    import json
    from pathlib import Path

    torch.set_num_threads(1)
    out = Path(__file__).resolve().parents[2] / "tests/golden/fit/energy_torch.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(fixtures(), indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
