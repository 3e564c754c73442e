//! The fitting energy against its torch twin (`python/nemo_torch/fit_energy.py`): the analytic
//! gradient against autograd, and nemo-fit's L-BFGS against `torch.optim.LBFGS` iterate by
//! iterate (f64). Fixtures: `tests/golden/fit/energy_torch.json`; regenerate with
//! `PYTHONPATH=python .venv/bin/python -m nemo_torch.fit_energy` after changing the energy.

#[path = "common/energy_fixture.rs"]
mod energy_fixture;

use energy_fixture::{case, fixtures, floats};
use nemo_fit::Objective;
use nemo_fit::energy::kinematics::PARAMETER_COUNT;
use nemo_fit::lbfgs::{Lbfgs, LbfgsConfig};

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn analytic_gradient_equals_autograd() {
    let v = fixtures();
    for p in v["problems"].as_array().into_iter().flatten() {
        let c = case(&p["frame"]);
        let mut energy = c.energy();
        for probe in p["gradients"].as_array().into_iter().flatten() {
            let x = floats(&probe["x"]);
            let want = floats(&probe["gradient"]);
            let mut g = [0.0; PARAMETER_COUNT];
            let cost = energy.cost_and_gradient(&x, &mut g);
            let want_cost = probe["cost"].as_f64().unwrap_or(f64::NAN);
            assert!(
                (cost - want_cost).abs() <= 1e-12 * want_cost.abs(),
                "{}: cost {cost} torch {want_cost}",
                p["name"]
            );
            let scale = max_abs(want.iter().copied());
            let err = max_abs(g.iter().zip(&want).map(|(a, b)| a - b));
            assert!(err <= 1e-11 * scale, "{}: gradient off by {err:e} (max |g| {scale:e})", p["name"]);
        }
    }
}

#[test]
fn lbfgs_reproduces_torch_iterate_by_iterate() {
    let v = fixtures();
    let mut worst = 0.0f64;
    for p in v["problems"].as_array().into_iter().flatten() {
        let name = &p["name"];
        let c = case(&p["frame"]);
        let mut energy = c.energy();
        let iterates = p["iterates"].as_array().cloned().unwrap_or_default();
        let max_eval = p["max_eval"].as_u64().unwrap_or(0) as usize;
        let config = LbfgsConfig::default()
            .with_history_size(10)
            .with_learning_rate(1.0)
            .with_max_iterations(iterates.len())
            .with_max_evaluations(max_eval);
        let mut solver = Lbfgs::new(PARAMETER_COUNT, config);
        let mut x = floats(&p["x0"]);
        let mut seen: Vec<(Vec<f64>, usize, usize)> = Vec::new();
        solver.step_observed(&mut energy, &mut x, &mut |it| seen.push((it.x.to_vec(), it.iteration, it.evaluations)));
        // Torch's records repeat the last iterate once it has stopped; ours end there.
        let distinct = iterates.iter().map(|i| i["n_iter"].as_u64().unwrap_or(0)).max().unwrap_or(0) as usize;
        assert_eq!(seen.len(), distinct, "{name}: iterations");
        for (k, (x_k, n_iter, evals)) in seen.iter().enumerate() {
            let want = &iterates[k];
            let want_x = floats(&want["x"]);
            let scale = max_abs(want_x.iter().copied()).max(1e-300);
            let rel = max_abs(x_k.iter().zip(&want_x).map(|(a, b)| a - b)) / scale;
            worst = worst.max(rel);
            assert!(rel <= 1e-8, "{name}: iterate {} off by {rel:e} relative", k + 1);
            assert_eq!(*n_iter as u64, want["n_iter"].as_u64().unwrap_or(0), "{name}: n_iter at {}", k + 1);
            assert_eq!(*evals as u64, want["func_evals"].as_u64().unwrap_or(0), "{name}: func_evals at {}", k + 1);
        }
    }
    eprintln!("worst relative iterate difference against torch: {worst:e}");
}
