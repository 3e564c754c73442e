//! The fitting-energy fixtures (`tests/golden/fit/energy_torch.json`, written by
//! `python -m nemo_torch.fit_energy`) as nemo-fit's types: shared by the torch golden test and
//! the solver benchmark (`#[path]`-included by both).

use std::path::PathBuf;

use glam::{DQuat, DVec3};
use nemo_fit::energy::kinematics::{PARAMETER_COUNT, Prediction};
use nemo_fit::energy::{EnergyWeights, FittingEnergy, HandLoss, Targets};
use nemo_fit::robust::ScaledBarron;
use serde_json::Value;

pub fn fixtures() -> Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden/fit/energy_torch.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (regenerate with `python -m nemo_torch.fit_energy`)", path.display()));
    let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(v["format"], "nemo-fit-energy-golden");
    assert_eq!(v["version"], 1, "fixture version changed: update this test with the generator");
    v
}

pub fn floats(v: &Value) -> Vec<f64> {
    v.as_array().map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect()).unwrap_or_default()
}

pub fn vec3(v: &Value) -> DVec3 {
    let f = floats(v);
    DVec3::new(f[0], f[1], f[2])
}

pub struct Case {
    pub prediction: Prediction,
    pub targets: Targets,
    pub previous: Option<[f64; PARAMETER_COUNT]>,
    pub weights: EnergyWeights,
}

impl Case {
    pub fn energy(&self) -> FittingEnergy<'_> {
        FittingEnergy::new(&self.prediction, &self.targets, self.previous.as_ref(), self.weights)
    }
}

/// One fixture problem's `frame` as the energy's inputs.
pub fn case(frame: &Value) -> Case {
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
