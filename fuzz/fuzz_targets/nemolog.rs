//! A whole `.nemolog` of any content, read, then resampled to 60 Hz: resampling must stay
//! bounded by the log however its timestamps are spread, and give finite poses.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(log) = nemo_core::log::parse_log(text, "fuzz.nemolog") else {
        return;
    };
    let Ok(r) = nemo_core::log::resample(&log, 60.0) else {
        return;
    };
    // At most MAX_INTERPOLATED_GAP_S · 60 + 1 output frames per recorded frame.
    let bound = log.frames.len() * (nemo_core::log::MAX_INTERPOLATED_GAP_S * 60.0) as usize + log.frames.len();
    assert!(r.frames.len() <= bound, "{} frames from {}", r.frames.len(), log.frames.len());
    for f in &r.frames {
        assert!(f.hmd.head.rotation.is_finite() && f.hmd.head.position_m.is_finite());
    }
});
