"""Golden fixtures for nemo-fit's L-BFGS: what torch.optim.LBFGS(line_search_fn="strong_wolfe")
does, iterate by iterate, in float64.

    cd /work/main && PYTHONPATH=python .venv/bin/python -m nemo_torch.fit_golden

Writes `tests/golden/fit/lbfgs_torch.json` (read by `crates/nemo-fit/tests/torch_lbfgs.rs`):
per problem the solver settings, the start point, every iterate (x after each iteration, the
cost there, the step length, torch's `n_iter` and `func_evals` counters at that point), and per
`step()` call the returned loss and the counters after it.

Each problem is one function returning a dict (`PROBLEMS` lists them); a new problem is a new
function. The objectives compute cost and gradient by hand with Python floats in a fixed
sequential order (no autograd, no torch reductions), so the Rust test's objective produces the
same bits and any difference the test sees comes from the solver alone.

The iterates are recorded by subclassing LBFGS: `_add_grad` outside `_directional_evaluate` is
the real parameter update of an iteration. The line-search phases are observed by wrapping
`torch.optim.lbfgs._cubic_interpolate` (called with bounds while bracketing extrapolates,
without while zooming); the script asserts that the problems meant to exercise a phase do.
"""

import json
import math
import os

import torch
import torch.optim.lbfgs as torch_lbfgs

FORMAT_VERSION = 1
OUT = os.path.join("tests", "golden", "fit", "lbfgs_torch.json")
BARRON_OUT = os.path.join("tests", "golden", "fit", "barron_reference.json")
REGENERATE = "cd /work/main && PYTHONPATH=python .venv/bin/python -m nemo_torch.fit_golden"


# ---------------------------------------------------------------------------------------------
# Objectives: (cost, gradient) from a list of floats, in an order the Rust test repeats.


def rosenbrock(x):
    """Σ_{i<n−1} 100·(x_{i+1} − x_i²)² + (1 − x_i)²."""
    n = len(x)
    cost = 0.0
    gradient = [0.0] * n
    for i in range(n - 1):
        a = x[i + 1] - x[i] * x[i]
        b = 1.0 - x[i]
        cost += 100.0 * a * a + b * b
        gradient[i] += -400.0 * x[i] * a - 2.0 * b
        gradient[i + 1] += 200.0 * a
    return cost, gradient


def quadratic(x, curvatures, center):
    """Σ ½·h_i·(x_i − c_i)²."""
    cost = 0.0
    gradient = [0.0] * len(x)
    for i, (h, c) in enumerate(zip(curvatures, center)):
        r = x[i] - c
        cost += 0.5 * h * r * r
        gradient[i] = h * r
    return cost, gradient


def pseudo_huber(x, weights, center):
    """Σ w_i·(√(1 + (x_i − c_i)²) − 1): quadratic near the centre, linear far out, so a long
    step overshoots (zoom) and a short one undershoots (extrapolation)."""
    cost = 0.0
    gradient = [0.0] * len(x)
    for i, (w, c) in enumerate(zip(weights, center)):
        r = x[i] - c
        root = math.sqrt(1.0 + r * r)
        cost += w * (root - 1.0)
        gradient[i] = w * r / root
    return cost, gradient


def make_objective(spec):
    kind = spec["kind"]
    if kind == "rosenbrock":
        return rosenbrock
    if kind == "quadratic":
        return lambda x: quadratic(x, spec["curvatures"], spec["center"])
    if kind == "pseudo_huber":
        return lambda x: pseudo_huber(x, spec["weights"], spec["center"])
    raise ValueError(kind)


# ---------------------------------------------------------------------------------------------
# The recorder.


class RecordingLBFGS(torch.optim.LBFGS):
    """LBFGS that records each iteration's update."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.iterates = []
        self.evaluations = 0
        self._in_evaluate = False
        self._trial_costs = {}

    def _directional_evaluate(self, closure, x, t, d):
        self._in_evaluate = True
        loss, flat_grad = super()._directional_evaluate(closure, x, t, d)
        self._in_evaluate = False
        self._trial_costs[float(t)] = loss
        return loss, flat_grad

    def _add_grad(self, step_size, update):
        super()._add_grad(step_size, update)
        if self._in_evaluate:
            return
        state = self.state[self._params[0]]
        t = float(step_size)
        self.iterates.append(
            {
                "x": self._params[0].detach().tolist(),
                # The accepted step is one of this line search's trials (or 0: no move).
                "cost": self._trial_costs.get(t),
                "step": t,
                "iteration": state["n_iter"],
                "evaluations": self.evaluations,
            }
        )
        self._trial_costs = {}


class PhaseCounter:
    """Counts `_cubic_interpolate` calls: with bounds = bracketing extrapolation, without = zoom."""

    def __init__(self):
        self.extrapolations = 0
        self.zooms = 0
        self._original = torch_lbfgs._cubic_interpolate

    def __enter__(self):
        def counting(*args, bounds=None):
            if bounds is None:
                self.zooms += 1
            else:
                self.extrapolations += 1
            return self._original(*args, bounds=bounds)

        torch_lbfgs._cubic_interpolate = counting
        return self

    def __exit__(self, *exc):
        torch_lbfgs._cubic_interpolate = self._original


def run(name, description, objective, x0, config, steps=1):
    """Runs `steps` calls of LBFGS.step() from x0 and returns the fixture dict."""
    cost_and_gradient = make_objective(objective)
    param = torch.tensor(x0, dtype=torch.float64, requires_grad=True)
    optimizer = RecordingLBFGS(
        [param],
        lr=config["learning_rate"],
        max_iter=config["max_iterations"],
        max_eval=config["max_evaluations"],
        tolerance_grad=config["tolerance_grad"],
        tolerance_change=config["tolerance_change"],
        history_size=config["history_size"],
        line_search_fn="strong_wolfe",
    )

    def closure():
        optimizer.evaluations += 1
        cost, gradient = cost_and_gradient(param.detach().tolist())
        param.grad = torch.tensor(gradient, dtype=torch.float64)
        return torch.tensor(cost, dtype=torch.float64)

    step_records = []
    with PhaseCounter() as phases:
        for _ in range(steps):
            loss = optimizer.step(closure)
            state = optimizer.state[param]
            step_records.append(
                {"initial_cost": float(loss), "n_iter": state["n_iter"], "func_evals": state["func_evals"]}
            )
    final_cost, final_gradient = cost_and_gradient(param.detach().tolist())
    return {
        "name": name,
        "description": description,
        "objective": objective,
        "dimension": len(x0),
        "config": config,
        "x0": x0,
        "steps": step_records,
        "iterates": optimizer.iterates,
        "final_x": param.detach().tolist(),
        "final_cost": final_cost,
        "final_gradient_max_abs": max(abs(g) for g in final_gradient),
        "line_search": {"extrapolations": phases.extrapolations, "zooms": phases.zooms},
    }


def config(learning_rate=1.0, max_iterations=20, max_evaluations=None, tolerance_grad=1e-7,
           tolerance_change=1e-9, history_size=100):
    """torch's defaults, with max_eval resolved as torch does."""
    if max_evaluations is None:
        max_evaluations = max_iterations * 5 // 4
    return {
        "learning_rate": learning_rate,
        "max_iterations": max_iterations,
        "max_evaluations": max_evaluations,
        "tolerance_grad": tolerance_grad,
        "tolerance_change": tolerance_change,
        "history_size": history_size,
    }


# ---------------------------------------------------------------------------------------------
# The problems: one function each.


def rosenbrock_2d():
    return run(
        "rosenbrock_2d",
        "Rosenbrock in 2-D from (−1.2, 1), HMD-NeMo's history 10, run to convergence",
        {"kind": "rosenbrock"},
        [-1.2, 1.0],
        config(max_iterations=200, history_size=10),
    )


def rosenbrock_100d():
    x0 = [-1.2 if i % 2 == 0 else 1.0 for i in range(100)]
    return run(
        "rosenbrock_100d",
        "Rosenbrock in 100-D from (−1.2, 1, −1.2, 1, …), history 10, run to convergence",
        {"kind": "rosenbrock"},
        x0,
        config(max_iterations=1000, history_size=10),
    )


def scaled_quadratic():
    n = 16
    curvatures = [10.0 ** (4.0 * i / (n - 1)) for i in range(n)]
    return run(
        "scaled_quadratic",
        "½Σh_i(x_i − 1)², h from 1 to 1e4 log-spaced, 16-D, from 0, torch's default history 100",
        {"kind": "quadratic", "curvatures": curvatures, "center": [1.0] * n},
        [0.0] * n,
        config(max_iterations=100),
    )


def line_search_zoom():
    n = 4
    return run(
        "line_search_zoom",
        "pseudo-Huber, 4-D, lr 10 from far out: first trials overshoot, the search brackets and zooms",
        {"kind": "pseudo_huber", "weights": [1.0, 2.0, 0.5, 3.0], "center": [0.5, -1.0, 2.0, 0.0]},
        [8.0, 6.0, -7.0, 9.0][:n],
        config(learning_rate=10.0, max_iterations=50, history_size=5),
    )


def line_search_extrapolate():
    return run(
        "line_search_extrapolate",
        "pseudo-Huber, 4-D, lr 0.01: first trials fall short, the search extrapolates",
        {"kind": "pseudo_huber", "weights": [1.0, 2.0, 0.5, 3.0], "center": [0.5, -1.0, 2.0, 0.0]},
        [8.0, 6.0, -7.0, 9.0],
        config(learning_rate=0.01, max_iterations=50, history_size=5),
    )


def rosenbrock_2d_steps():
    return run(
        "rosenbrock_2d_steps",
        "Rosenbrock 2-D, eight step() calls of max_iter 4 (max_eval 5) on one optimiser: persisted state",
        {"kind": "rosenbrock"},
        [-1.2, 1.0],
        config(max_iterations=4, history_size=10),
        steps=8,
    )


PROBLEMS = [
    rosenbrock_2d,
    rosenbrock_100d,
    scaled_quadratic,
    line_search_zoom,
    line_search_extrapolate,
    rosenbrock_2d_steps,
]


# ---------------------------------------------------------------------------------------------
# The reduction orders nemo-fit's src/linalg.rs assumes, checked against this machine's torch.


def _fma(a, b, c):
    from fractions import Fraction

    return float(Fraction(a) * Fraction(b) + Fraction(c))


def _model_dot(a, b):
    """MKL's AVX-512 ddot as src/linalg.rs models it: 4 × 8 FMA accumulators, the tail's whole
    8-vectors into accumulators 0, 1, 0, the last n % 8 into accumulator 0, pairwise combine,
    halving lane tree."""
    n = len(a)
    acc = [[0.0] * 8 for _ in range(4)]
    blocks = n // 32 * 32
    for i in range(n):
        row = (i // 8) % 4 if i < blocks else ((0, 1, 0)[(i - blocks) // 8] if i < n - n % 8 else 0)
        acc[row][i % 8] = _fma(a[i], b[i], acc[row][i % 8])
    lanes = [(acc[0][k] + acc[1][k]) + (acc[2][k] + acc[3][k]) for k in range(8)]
    while len(lanes) > 1:
        half = len(lanes) // 2
        lanes = [lanes[k] + lanes[k + half] for k in range(half)]
    return lanes[0]


def _model_sum(v):
    """ATen's cascade sum for n < 256 (no cascade level fires): 4-lane vectors, 4 accumulators,
    vector remainder into accumulator 0, scalar tail first then the lanes."""
    n = len(v)
    vectors = n // 4
    rows = vectors // 4
    acc = [[0.0] * 4 for _ in range(4)]
    for r in range(rows):
        for k in range(4):
            for lane in range(4):
                acc[k][lane] += v[(r * 4 + k) * 4 + lane]
    for vector in range(rows * 4, vectors):
        for lane in range(4):
            acc[0][lane] += v[vector * 4 + lane]
    for k in range(1, 4):
        for lane in range(4):
            acc[0][lane] += acc[k][lane]
    total = 0.0
    for value in v[vectors * 4:]:
        total += value
    for lane in range(4):
        total += acc[0][lane]
    return total


def kernel_orders():
    """Whether torch's dot, add_(alpha=) and sum on this machine round as src/linalg.rs does,
    on random vectors of the fixtures' sizes and a few more. All true on the development VM
    (torch 2.15, MKL, AVX-512); a false means the fixtures cannot be matched bit for bit."""
    import random

    rng = random.Random(0)
    sample = lambda n: [rng.uniform(-1, 1) * 10 ** rng.uniform(-3, 3) for _ in range(n)]  # noqa: E731
    dot_ok = add_ok = sum_ok = True
    for n in [2, 4, 8, 16, 25, 32, 33, 64, 100, 128, 159]:
        for _ in range(10):
            a, b = sample(n), sample(n)
            dot_ok &= torch.tensor(a).dot(torch.tensor(b)).item() == _model_dot(a, b)
            alpha = rng.uniform(-2, 2)
            q = torch.tensor(a)
            q.add_(torch.tensor(b), alpha=alpha)
            add_ok &= q.tolist() == [_fma(alpha, y, x) for x, y in zip(a, b)]
            v = [abs(x) for x in a]
            sum_ok &= torch.tensor(a).abs().sum().item() == _model_sum(v)
    return {"dot": dot_ok, "add_alpha_fma": add_ok, "abs_sum": sum_ok}


# ---------------------------------------------------------------------------------------------
# Barron's loss: reference values at 50 significant digits (mpmath), for nemo-fit's robust.rs.

BARRON_ALPHAS = [-1e6, -50.0, -10.0, -2.0, -0.5, -1e-6, 1e-6, 1e-3, 0.5, 1.0, 1.5, 2.0 - 1e-6, 2.0 + 1e-6, 3.0, 8.0]
BARRON_XS = [-3.0, -0.7, -0.01, 1e-5, 0.2, 1.3, 4.0, 25.0]
BARRON_SCALE = 0.9
SCALED_RESIDUALS_M = [0.0, 1e-5, 1e-4, 1e-3, 2e-3, 5e-3, 0.01, 0.05, 0.3]


def barron_reference():
    """ρ(x, α, c) and dρ/dx from the paper's formula, exactly (no clamps), and the limits at
    α = 0, 2, ±∞; and HMD-NeMo's E_r(R; −10, 2e−4, 2e−3) with dE/d(R²)."""
    import mpmath

    mpmath.mp.dps = 50
    c = mpmath.mpf(BARRON_SCALE)

    def rho(x, alpha):
        x = mpmath.mpf(x)
        z = (x / c) ** 2
        if alpha == "-inf":
            return 1 - mpmath.exp(-z / 2), x / c**2 * mpmath.exp(-z / 2)
        if alpha == "inf":
            return mpmath.exp(z / 2) - 1, x / c**2 * mpmath.exp(z / 2)
        a = mpmath.mpf(alpha)
        if a == 0:
            return mpmath.log(z / 2 + 1), x / c**2 / (z / 2 + 1)
        if a == 2:
            return z / 2, x / c**2
        b = abs(a - 2)
        return b / a * ((z / b + 1) ** (a / 2) - 1), x / c**2 * (z / b + 1) ** (a / 2 - 1)

    rows = []
    for alpha in BARRON_ALPHAS + [0.0, 2.0, "-inf", "inf"]:
        for x in BARRON_XS:
            if alpha == "inf" and abs(x) > 4.0:
                continue  # exp(z/2) beyond 87.5: the clamped region, tested in Rust
            value, derivative = rho(x, alpha)
            rows.append({"alpha": alpha, "x": x, "value": float(value), "derivative": float(derivative)})
    a, b, c_ht = mpmath.mpf(-10), mpmath.mpf("2e-4"), mpmath.mpf("2e-3")
    scaled = []
    for r in SCALED_RESIDUALS_M:
        r_sq = mpmath.mpf(r) ** 2
        inner = r_sq / c_ht**2 / abs(a - 2) + 1
        value = b * abs(a - 2) / a * (inner ** (a / 2) - 1)
        derivative_sq = b / 2 / c_ht**2 * inner ** (a / 2 - 1)
        scaled.append({"r": r, "value": float(value), "derivative_sq": float(derivative_sq)})
    return {
        "format_version": FORMAT_VERSION,
        "regenerate": REGENERATE,
        "scale": BARRON_SCALE,
        "rho": rows,
        "hmd_nemo_ht": {"a": -10.0, "b": 2e-4, "c": 2e-3, "values": scaled},
    }


def main():
    torch.set_num_threads(1)
    torch.set_default_dtype(torch.float64)
    problems = [problem() for problem in PROBLEMS]
    by_name = {p["name"]: p for p in problems}
    zoom = by_name["line_search_zoom"]["line_search"]
    extrapolate = by_name["line_search_extrapolate"]["line_search"]
    if zoom["zooms"] == 0:
        raise SystemExit("line_search_zoom never zoomed: change its start or learning rate")
    if extrapolate["extrapolations"] == 0:
        raise SystemExit("line_search_extrapolate never extrapolated: change its learning rate")
    document = {
        "format_version": FORMAT_VERSION,
        "regenerate": REGENERATE,
        "torch_version": torch.__version__,
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "kernel_orders": kernel_orders(),
        "problems": problems,
    }
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        json.dump(document, f, separators=(",", ":"))
        f.write("\n")
    with open(BARRON_OUT, "w") as f:
        json.dump(barron_reference(), f, indent=1)
        f.write("\n")
    print(f"wrote {BARRON_OUT}")
    print(f"torch's reduction orders as src/linalg.rs models them: {document['kernel_orders']}")
    for p in problems:
        last = p["steps"][-1]
        print(
            f"{p['name']}: {len(p['iterates'])} iterates, n_iter {last['n_iter']}, func_evals "
            f"{last['func_evals']}, final cost {p['final_cost']:.3e}, line search {p['line_search']}"
        )
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
