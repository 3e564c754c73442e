"""nemo-fit's L-BFGS against argmin, torch.optim.LBFGS and scipy's L-BFGS-B, one table.

    scripts/bench_fit.sh [repetitions]

The Rust rows (nemo-fit, argmin) come as JSON lines from
`cargo run --release -p nemo-fit --example bench_solvers`, passed in with `--rust`; this
module times the Python solvers on the same problems and prints every row with its median and
its ratio to nemo-fit's median in the same case. A case is a name in `CASES` mapping solver
names to functions that run one solve and return (iterations, evaluations, x); add a case here
and in the example (same name) to get a new block of rows.

Settings shared with the Rust example: start (−1.2, 1, −1.2, 1, …), memory 10, stop on
max|∇f| ≤ 1e-5 (torch's tolerance_grad, scipy's gtol; argmin: 2-norm, stricter), change
tests off (torch tolerance_change 1e-15, scipy ftol 0). The objectives are vectorised (torch
tensor ops, numpy) with the analytic gradient, the fastest closure each library's users write.

Case `fit_frame`: one frame's fitting energy, the fixture problem `l2_left_robust_right` of
`tests/golden/fit/energy_torch.json` (33 parameters, from its x0 = 0), memory 10, change tests
off as above, but stopped on max|∇E| ≤ 1e-4 (FIT_GRADIENT_TOLERANCE; argmin: 2-norm ≤ 1e-4,
stricter): the energy is badly conditioned near its minimum and torch needs 448 iterations and
~13 s per solve for 1e-5 on this VM, against 133 iterations for 1e-4. torch runs
`fit_energy.energy` with autograd (its users' closure); scipy gets the same torch energy and
autograd gradient converted to numpy, so scipy's time includes the torch energy's cost (per
evaluation, the same as torch's). The Rust rows use `FittingEnergy`, whose analytic gradient
matches this autograd to 1e-11 (crates/nemo-fit/tests/torch_energy.rs). A third row runs
scipy on `NumpyFitEnergy`, the same energy and analytic gradient in plain numpy (no torch in
the loop).
"""

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from nemo_torch.fit_energy import frame_from_json

DIMENSION = 100
HISTORY = 10
GRADIENT_TOLERANCE = 1e-5
MAX_ITERATIONS = 100_000
FIT_GRADIENT_TOLERANCE = 1e-4
FIT_PROBLEM = "l2_left_robust_right"
FIXTURES = Path(__file__).resolve().parents[2] / "tests/golden/fit/energy_torch.json"


def start():
    return [-1.2 if i % 2 == 0 else 1.0 for i in range(DIMENSION)]


def rosenbrock_numpy(x):
    a = x[1:] - x[:-1] ** 2
    b = 1.0 - x[:-1]
    cost = float(np.sum(100.0 * a * a + b * b))
    gradient = np.zeros_like(x)
    gradient[:-1] = -400.0 * x[:-1] * a - 2.0 * b
    gradient[1:] += 200.0 * a
    return cost, gradient


def torch_lbfgs():
    x = torch.tensor(start(), dtype=torch.float64, requires_grad=True)
    optimizer = torch.optim.LBFGS(
        [x], lr=1.0, max_iter=MAX_ITERATIONS, max_eval=10 * MAX_ITERATIONS, tolerance_grad=GRADIENT_TOLERANCE,
        tolerance_change=1e-15, history_size=HISTORY, line_search_fn="strong_wolfe",
    )

    def closure():
        with torch.no_grad():
            v = x.detach()
            a = v[1:] - v[:-1] ** 2
            b = 1.0 - v[:-1]
            cost = torch.sum(100.0 * a * a + b * b)
            gradient = torch.zeros_like(v)
            gradient[:-1] = -400.0 * v[:-1] * a - 2.0 * b
            gradient[1:] += 200.0 * a
        x.grad = gradient
        return cost

    optimizer.step(closure)
    state = optimizer.state[x]
    return state["n_iter"], f"{state['func_evals']} cost+gradient", x.detach().numpy().copy()


def scipy_lbfgsb():
    from scipy.optimize import minimize

    result = minimize(
        rosenbrock_numpy, np.array(start()), jac=True, method="L-BFGS-B",
        options={"maxcor": HISTORY, "gtol": GRADIENT_TOLERANCE, "ftol": 0.0, "maxiter": MAX_ITERATIONS,
                 "maxfun": 10 * MAX_ITERATIONS},
    )
    return result.nit, f"{result.nfev} cost+gradient", result.x


def fit_problem():
    """The fixture frame as `fit_energy.energy` takes it (tensors, float64), and its x0."""
    with open(FIXTURES) as f:
        problem = next(p for p in json.load(f)["problems"] if p["name"] == FIT_PROBLEM)
    frame = frame_from_json(problem["frame"])
    return frame, problem["x0"]


_FIT = None


def fit():
    global _FIT
    if _FIT is None:
        _FIT = fit_problem()
    return _FIT


def fit_energy_numpy(x):
    """The torch energy and its autograd gradient at a numpy point, as numpy."""
    from nemo_torch.fit_energy import energy

    frame, _ = fit()
    v = torch.tensor(x, dtype=torch.float64, requires_grad=True)
    e = energy(v, frame)
    e.backward()
    return float(e.detach()), v.grad.numpy().copy()


def _matrix(q):
    """Rotation matrix of a unit (w, x, y, z) quaternion."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class NumpyFitEnergy:
    """`fit_energy.energy` in plain numpy with the analytic gradient of nemo-fit's
    `FittingEnergy` (FK as rotation matrices; each effector's world gradient pushed through
    the lever arms of its fit ancestors), the closure a scipy user without torch writes."""

    def __init__(self, frame):
        from nemo_torch import fit_energy as fe

        self.fe = fe
        self.local = [_matrix(q) for q in frame["local_wxyz"].numpy()]
        self.root = frame["root_m"].numpy()
        self.offsets = frame["offsets_m"].numpy()
        self.w = frame["weights"]
        self.head = frame["head_m"].numpy()
        self.previous = None if frame["previous"] is None else frame["previous"].numpy()
        # (effector, target, weight for L2 or None, robust parameters)
        self.terms = [(fe.HEAD, self.head, self.w["head"], None)]
        for wrist, hand in zip([fe.LEFT_WRIST, fe.RIGHT_WRIST], frame["hands"]):
            if hand is not None:
                l2 = hand["loss"] == "l2"
                self.terms.append((wrist, hand["target_m"].numpy(), self.w["hand_l2"] if l2 else None, hand["robust"]))
        for arm, anchor in zip(fe.ARM_JOINTS, frame.get("arm_anchors", [None, None])):
            if anchor is not None:
                for j, t in zip(arm, anchor["positions_m"]):
                    self.terms.append((j, t.numpy(), anchor["weight"], None))
        self.ancestors = {}
        for e, *_ in self.terms:
            chain, j = set(), e
            while j >= 0:
                chain.add(j)
                j = fe.PARENTS[j]
            self.ancestors[e] = [(k, j) for k, j in enumerate(fe.FIT_JOINTS) if j in chain]

    def __call__(self, x):
        fe, w = self.fe, self.w
        n_rot = 3 * len(fe.FIT_JOINTS)
        local = list(self.local)
        increments = []
        for k, j in enumerate(fe.FIT_JOINTS):
            half = 0.5 * x[3 * k : 3 * k + 3]
            norm = np.sqrt(1.0 + half @ half)
            q = np.array([1.0, *half]) / norm
            increments.append((q, norm))
            local[j] = local[j] @ _matrix(q)
        world_r, world_p = [local[0]], [self.root + x[n_rot:]]
        for j in range(1, 22):
            p = fe.PARENTS[j]
            world_r.append(world_r[p] @ local[j])
            world_p.append(world_p[p] + world_r[p] @ self.offsets[j])
        cost, gradient = 0.0, np.zeros_like(x)
        for e, target, weight, robust in self.terms:
            r = world_p[e] - target
            s = r @ r
            if weight is not None:
                cost += weight * s
                dcost_ds = weight
            else:
                a, b, c = robust["a"], robust["b"], robust["c"]
                k = abs(a - 2.0)
                base = s / (c * c) / k + 1.0
                cost += b * k / a * (base ** (a / 2.0) - 1.0)
                dcost_ds = b / (2.0 * c * c) * base ** (a / 2.0 - 1.0)
            g = 2.0 * dcost_ds * r
            for k, j in self.ancestors[e]:
                dphi = world_r[j].T @ np.cross(world_p[e] - world_p[j], g)
                q, norm = increments[k]
                gradient[3 * k : 3 * k + 3] += (dphi * q[0] + np.cross(q[1:], dphi)) / norm
            gradient[n_rot:] += g
        lam = np.full(len(x), w["pose"])
        lam[n_rot:] = w["root"]
        cost += float(lam @ (x * x))
        gradient += 2.0 * lam * x
        if self.previous is not None:
            lam_s = np.full(len(x), w["smooth_pose"])
            lam_s[n_rot:] = w["smooth_root"]
            d = x - self.previous
            cost += float(lam_s @ (d * d))
            gradient += 2.0 * lam_s * d
        return cost * w["scale"], gradient * w["scale"]


def scipy_lbfgsb_fit_numpy():
    from scipy.optimize import minimize

    frame, x0 = fit()
    result = minimize(
        NumpyFitEnergy(frame), np.array(x0), jac=True, method="L-BFGS-B",
        options={"maxcor": HISTORY, "gtol": FIT_GRADIENT_TOLERANCE, "ftol": 0.0, "maxiter": MAX_ITERATIONS,
                 "maxfun": 10 * MAX_ITERATIONS},
    )
    return result.nit, f"{result.nfev} cost+gradient", result.x


def torch_lbfgs_fit():
    from nemo_torch.fit_energy import energy

    frame, x0 = fit()
    x = torch.tensor(x0, dtype=torch.float64, requires_grad=True)
    optimizer = torch.optim.LBFGS(
        [x], lr=1.0, max_iter=MAX_ITERATIONS, max_eval=10 * MAX_ITERATIONS, tolerance_grad=FIT_GRADIENT_TOLERANCE,
        tolerance_change=1e-15, history_size=HISTORY, line_search_fn="strong_wolfe",
    )

    def closure():
        optimizer.zero_grad()
        e = energy(x, frame)
        e.backward()
        return e

    optimizer.step(closure)
    state = optimizer.state[x]
    return state["n_iter"], f"{state['func_evals']} cost+gradient", x.detach().numpy().copy()


def scipy_lbfgsb_fit():
    from scipy.optimize import minimize

    _, x0 = fit()
    result = minimize(
        fit_energy_numpy, np.array(x0), jac=True, method="L-BFGS-B",
        options={"maxcor": HISTORY, "gtol": FIT_GRADIENT_TOLERANCE, "ftol": 0.0, "maxiter": MAX_ITERATIONS,
                 "maxfun": 10 * MAX_ITERATIONS},
    )
    return result.nit, f"{result.nfev} cost+gradient", result.x


CASES = {
    "rosenbrock_100": {"torch LBFGS": torch_lbfgs, "scipy L-BFGS-B": scipy_lbfgsb},
    "fit_frame": {
        "torch LBFGS": torch_lbfgs_fit, "scipy L-BFGS-B (torch energy)": scipy_lbfgsb_fit,
        "scipy L-BFGS-B (numpy energy)": scipy_lbfgsb_fit_numpy,
    },
}
# Each case's cost and gradient at the final point, for the table's columns.
OBJECTIVES = {"rosenbrock_100": rosenbrock_numpy, "fit_frame": fit_energy_numpy}


def time_python(case, name, solve, repetitions):
    solve()  # warm-up (imports, first-call dispatch), not timed
    times_ms = []
    for _ in range(repetitions):
        begin = time.perf_counter()
        iterations, evaluations, x = solve()
        times_ms.append((time.perf_counter() - begin) * 1e3)
    median_ms = statistics.median(times_ms)
    cost, gradient = OBJECTIVES[case](np.asarray(x, dtype=np.float64))
    return {
        "case": case, "solver": name, "median_ms": median_ms, "per_iteration_us": median_ms * 1e3 / max(iterations, 1),
        "iterations": iterations, "evaluations": evaluations, "final_cost": cost,
        "final_max_abs_gradient": float(np.max(np.abs(gradient))), "repetitions": repetitions,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rust", help="JSON lines from the bench_solvers example")
    parser.add_argument("--repetitions", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    if args.rust:
        with open(args.rust) as f:
            rows += [json.loads(line) for line in f if line.strip()]
    for case, solvers in CASES.items():
        for name, solve in solvers.items():
            rows.append(time_python(case, name, solve, args.repetitions))
    for case in dict.fromkeys(r["case"] for r in rows):
        block = [r for r in rows if r["case"] == case]
        nemo = next((r["median_ms"] for r in block if r["solver"] == "nemo-fit" and "median_ms" in r), None)
        print(f"\n{case}")
        print("| solver | median ms | per iteration µs | iterations | evaluations | final max abs gradient | × nemo-fit |")
        print("|---|---|---|---|---|---|---|")
        for r in block:
            if "error" in r:
                print(f"| {r['solver']} | error: {r['error']} | | | | | |")
                continue
            ratio = f"{r['median_ms'] / nemo:.2f}" if nemo else "—"
            print(
                f"| {r['solver']} | {r['median_ms']:.3f} | {r['per_iteration_us']:.2f} | {r['iterations']} | "
                f"{r['evaluations']} | {r['final_max_abs_gradient']:.1e} | {ratio} |"
            )


if __name__ == "__main__":
    main()
