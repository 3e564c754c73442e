//! The fitting energy against its torch twin (`python/nemo_torch/fit_energy.py`): the analytic
//! gradient against autograd, and nemo-fit's L-BFGS against `torch.optim.LBFGS` iterate by
//! iterate (f64). Fixtures: `tests/golden/fit/energy_torch.json`; regenerate with
//! `PYTHONPATH=python .venv/bin/python -m nemo_torch.fit_energy` after changing the energy.

use std::path::PathBuf;

use glam::{DQuat, DVec3};
use nemo_fit::Objective;
use nemo_fit::energy::kinematics::{PARAMETER_COUNT, Prediction};
use nemo_fit::energy::{EnergyWeights, FittingEnergy, HandLoss, Targets};
use nemo_fit::lbfgs::{Lbfgs, LbfgsConfig};
use nemo_fit::robust::ScaledBarron;
use serde_json::Value;

fn fixtures() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden/fit/energy_torch.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (regenerate with `python -m nemo_torch.fit_energy`)", path.display()));
    let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(v["format"], "nemo-fit-energy-golden");
    assert_eq!(v["version"], 1, "fixture version changed: update this test with the generator");
    v
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()).unwrap_or_default()
}

fn vec3(v: &Value) -> DVec3 {
    let f = floats(v);
    DVec3::new(f[0], f[1], f[2])
}

struct Case {
    prediction: Prediction,
    targets: Targets,
    previous: Option<[f64; PARAMETER_COUNT]>,
    weights: EnergyWeights,
}

fn case(frame: &Value) -> Case {
    let local: Vec<DQuat> = frame["local_wxyz"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|q| {
                    let q = floats(q);
                    DQuat::from_xyzw(q[1], q[2], q[3], q[0])
                })
                .collect()
        })
        .unwrap_or_default();
    let offsets: Vec<DVec3> = frame["offsets_m"].as_array().map(|a| a.iter().map(vec3).collect()).unwrap_or_default();
    let prediction = Prediction {
        local_rotations: std::array::from_fn(|j| local[j]),
        root_m: vec3(&frame["root_m"]),
        offsets_m: std::array::from_fn(|j| offsets[j]),
    };
    let hands = std::array::from_fn(|k| {
        let h = &frame["hands"][k];
        if h.is_null() {
            return None;
        }
        let loss = match h["loss"].as_str() {
            Some("l2") => HandLoss::L2,
            Some("robust") => {
                let r = &h["robust"];
                let get = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
                HandLoss::Robust(ScaledBarron { a: get("a"), b: get("b"), c: get("c") })
            }
            other => panic!("unknown loss {other:?}"),
        };
        Some((vec3(&h["target_m"]), loss))
    });
    let w = &frame["weights"];
    let get = |k: &str| w[k].as_f64().unwrap_or_else(|| panic!("weight {k} missing"));
    let weights = EnergyWeights {
        scale: get("scale"),
        head: get("head"),
        hand_l2: get("hand_l2"),
        pose: get("pose"),
        root: get("root"),
        smooth_pose: get("smooth_pose"),
        smooth_root: get("smooth_root"),
    };
    let previous = (!frame["previous"].is_null()).then(|| {
        let p = floats(&frame["previous"]);
        std::array::from_fn(|i| p[i])
    });
    let arm_anchors = std::array::from_fn(|k| {
        let a = &frame["arm_anchors"][k];
        (!a.is_null()).then(|| {
            let p: Vec<DVec3> = a["positions_m"].as_array().map(|v| v.iter().map(vec3).collect()).unwrap_or_default();
            ([p[0], p[1], p[2]], a["weight"].as_f64().unwrap_or(f64::NAN))
        })
    });
    Case { prediction, targets: Targets { head_m: vec3(&frame["head_m"]), hands, arm_anchors }, previous, weights }
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn analytic_gradient_equals_autograd() {
    let v = fixtures();
    for p in v["problems"].as_array().into_iter().flatten() {
        let c = case(&p["frame"]);
        let mut energy = FittingEnergy::new(&c.prediction, &c.targets, c.previous.as_ref(), c.weights);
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
        let mut energy = FittingEnergy::new(&c.prediction, &c.targets, c.previous.as_ref(), c.weights);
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
