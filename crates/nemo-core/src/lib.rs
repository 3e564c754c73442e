//! nemo-core: the canonical NeMo-22 skeleton and its forward kinematics, BVH motion data and
//! its retargeting onto NeMo-22, the headset signal HMD-NeMo consumes, and dataset
//! preparation for training.

mod bounded;
pub mod bvh;
pub mod checkpoint;
pub mod dataset;
pub mod fk;
pub mod headset;
pub mod log;
pub mod metrics;
pub mod model;
pub mod motion;
pub mod nn;
pub mod phases;
pub mod retarget;
pub mod rotation;
pub mod skeleton;
pub mod tensor;
pub mod visibility;

pub(crate) use bounded::{read_bounded, read_bounded_text};
