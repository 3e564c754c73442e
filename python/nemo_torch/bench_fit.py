"""nemo-fit's L-BFGS against argmin, torch.optim.LBFGS and scipy's L-BFGS-B, one table.

    scripts/bench_fit.sh [repetitions]

The Rust rows (nemo-fit, argmin) come as JSON lines from
`cargo run --release -p nemo-fit --example bench_rosenbrock`, passed in with `--rust`; this
module times the Python solvers on the same problems and prints every row with its median and
its ratio to nemo-fit's median in the same case. A case is a name in `CASES` mapping solver
names to functions that run one solve and return (iterations, evaluations, x); add a case here
and in the example (same name) to get a new block of rows.

Settings shared with the Rust example: start (−1.2, 1, −1.2, 1, …), memory 10, stop on
max|∇f| ≤ 1e-5 (torch's tolerance_grad, scipy's gtol; argmin: 2-norm, stricter), change
tests off (torch tolerance_change 1e-15, scipy ftol 0). The objectives are vectorised (torch
tensor ops, numpy) with the analytic gradient, the fastest closure each library's users write.
"""

import argparse
import json
import statistics
import time

import numpy as np
import torch

DIMENSION = 100
HISTORY = 10
GRADIENT_TOLERANCE = 1e-5
MAX_ITERATIONS = 100_000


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


CASES = {
    "rosenbrock_100": {"torch LBFGS": torch_lbfgs, "scipy L-BFGS-B": scipy_lbfgsb},
}


def time_python(case, name, solve, repetitions):
    solve()  # warm-up (imports, first-call dispatch), not timed
    times_ms = []
    for _ in range(repetitions):
        begin = time.perf_counter()
        iterations, evaluations, x = solve()
        times_ms.append((time.perf_counter() - begin) * 1e3)
    median_ms = statistics.median(times_ms)
    cost, gradient = rosenbrock_numpy(np.asarray(x, dtype=np.float64))
    return {
        "case": case, "solver": name, "median_ms": median_ms, "per_iteration_us": median_ms * 1e3 / max(iterations, 1),
        "iterations": iterations, "evaluations": evaluations, "final_cost": cost,
        "final_max_abs_gradient": float(np.max(np.abs(gradient))), "repetitions": repetitions,
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rust", help="JSON lines from the bench_rosenbrock example")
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
