//! HMD-NeMo in Rust: the network (`network.rs`), loaded from the PyTorch checkpoint; the
//! streaming session engines call once per frame (`session.rs`); many avatars at once
//! (`batch.rs`); a session's signal side alone (`signal.rs`); and what they share, each
//! stream's signal side and network side (`engine.rs`).

mod batch;
mod engine;
mod network;
mod reentry;
mod session;
mod shown;
mod signal;
mod smoothing;

pub use batch::{BatchSizeError, SessionBatch};
pub use engine::{FaultCounts, MAX_HEAD_STEP_M, MAX_HELD_FRAMES};
pub use network::{HmdNemo, LoadError, NetworkOutput, Trace};
pub use reentry::{MAX_REENTRY_EASING_FRAMES, REENTRY_EASING_FRAMES, ReentryEasing};
pub use session::{
    BodyPose, HEIGHT_ESTIMATE_FRAMES, MAX_STREAM_GAP_S, MAX_THREADS, Session, SettingError, USER_HEIGHT_RANGE_M,
    UserHeight, body_pose_from_output, is_finite, is_usable, rest_pose, run_log,
};
pub use shown::ShownBody;
pub use signal::{SessionSignal, SignalFrame};
pub use smoothing::{OUTPUT_SMOOTHING_STRENGTH, OutputSmoothing};

/// Architecture constants (the Python model's `model.py`).
pub const INPUTS: usize = 5;
pub const FEATURES: usize = 18;
pub const EMBED: usize = 128;
pub const HIDDEN: usize = 256;
pub const HEADS: usize = 4;
pub const FEED_FORWARD: usize = 512;
pub const ENCODER_LAYERS: usize = 4;
pub const OUTPUT: usize = 22 * 6 + 3;
pub const FORECAST: usize = 9;
