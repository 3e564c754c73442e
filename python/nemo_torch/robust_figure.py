"""Draws Barron's general robust loss as in the paper's Figure 1 — ρ(x, α, c) and its derivative
for several α — and HMD-NeMo's scaled form E_r(R; a, b, c) for a few settings, into
`docs/images/barron-loss.png`.

    cd /work/main && PYTHONPATH=python .venv/bin/python -m nemo_torch.robust_figure

The formulas are written here in numpy with the same special cases as nemo-fit's `robust.rs`
(α = 0, 2, ±∞ selected exactly), so the figure shows what the Rust code computes.
"""

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

OUT = os.path.join("docs", "images", "barron-loss.png")


def rho(x, alpha, c=1.0):
    """Barron's ρ(x, α, c) and dρ/dx."""
    z = (x / c) ** 2
    slope = x / c**2
    if alpha == -np.inf:
        return -np.expm1(-z / 2), slope * np.exp(-z / 2)
    if alpha == 0:
        return np.log1p(z / 2), slope / (z / 2 + 1)
    if alpha == 2:
        return z / 2, slope
    if alpha == np.inf:
        return np.expm1(z / 2), slope * np.exp(z / 2)
    b = abs(alpha - 2)
    log_base = np.log1p(z / b)
    return b / alpha * np.expm1(alpha / 2 * log_base), slope * np.exp((alpha / 2 - 1) * log_base)


def main():
    alphas = [2.0, 1.0, 0.0, -2.0, -np.inf]
    labels = {2.0: "α = 2 (L2)", 1.0: "α = 1 (pseudo-Huber)", 0.0: "α = 0 (Cauchy)", -2.0: "α = −2 (Geman–McClure)",
              -np.inf: "α = −∞ (Welsch)"}
    x = np.linspace(-6, 6, 1201)
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for alpha in alphas:
        value, derivative = rho(x, alpha)
        axes[0].plot(x, value, label=labels[alpha])
        axes[1].plot(x, derivative, label=labels[alpha])
    axes[0].set(title="Barron's ρ(x, α, c = 1)", xlabel="x", ylabel="ρ", ylim=(0, 8))
    axes[1].set(title="its derivative ∂ρ/∂x", xlabel="x", ylabel="∂ρ/∂x", ylim=(-3, 3))
    axes[0].legend(fontsize=8)
    residual_mm = np.linspace(0, 20, 801)
    settings = [(-10.0, 2e-4, 2e-3, "a = −10, b = 2e−4, c = 2 mm (HMD-NeMo, HT)"), (-10.0, 2e-4, 5e-3, "a = −10, b = 2e−4, c = 5 mm"),
                (-2.0, 2e-4, 2e-3, "a = −2, b = 2e−4, c = 2 mm"), (0.0, 2e-4, 2e-3, "a = 0, b = 2e−4, c = 2 mm")]
    for a, b, c, label in settings:
        value, _ = rho(residual_mm * 1e-3, a, c)
        axes[2].plot(residual_mm, b * value * 1e4, label=label)
    axes[2].set(title="HMD-NeMo's E_r(R; a, b, c) = b·ρ(R, a, c)", xlabel="residual R [mm]", ylabel="E_r [×1e−4]")
    axes[2].legend(fontsize=8)
    for axis in axes:
        axis.grid(alpha=0.3)
    figure.tight_layout()
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    figure.savefig(OUT, dpi=110)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
