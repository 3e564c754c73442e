//! The fault policy's counts as `nemo run` and `nemo eval` write them in their JSON.

use nemo_core::model::FaultCounts;

pub fn to_json(f: &FaultCounts) -> serde_json::Value {
    serde_json::json!({
        "held_frames": f.held_frames,
        "skipped_frames": f.skipped_frames,
        "bad_outputs": f.bad_outputs,
        "restarts": f.restarts,
        "hands_untracked_by_fault": f.dropped_hands,
    })
}
