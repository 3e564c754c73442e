//! A log from a canonical motion: what a headset would have recorded, with the motion as
//! ground truth.

use super::format::LogHeader;
use super::{LogFrame, TrackingLog};
use crate::headset::hmd_frame_from_body;
use crate::motion::Motion;
use crate::skeleton::Skeleton;
use crate::visibility::{Frustum, Scenario};

pub fn log_from_motion(
    motion: &Motion,
    skeleton: &Skeleton,
    frustum: &Frustum,
    scenario: Scenario,
    source: &str,
) -> TrackingLog {
    let frames = motion
        .poses
        .iter()
        .enumerate()
        .map(|(k, pose)| LogFrame {
            time_s: k as f64 / f64::from(motion.fps),
            hmd: frustum.apply(&hmd_frame_from_body(&pose.world(skeleton)), scenario),
            ground_truth: Some(*pose),
        })
        .collect();
    let scenario = match scenario {
        Scenario::Mc => "mc",
        Scenario::Ht => "ht",
    };
    TrackingLog { header: LogHeader::new(source, Some(f64::from(motion.fps)), Some(scenario)), frames }
}
