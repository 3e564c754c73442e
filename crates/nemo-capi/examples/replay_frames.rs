//! Write a log's frames, resampled to 60 Hz as `nemo run` does, in the replay tests' text
//! format (`nemo_capi::replay_frames_text`): what python/tests/test_capi.py feeds ctypes.
//! `cargo run --release -p nemo-capi --example replay_frames -- LOG OUT.txt`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(log), Some(out)) = (args.get(1), args.get(2)) else {
        return Err("usage: replay_frames LOG OUT.txt".into());
    };
    let log = nemo_core::log::resample(&nemo_core::log::read_log(std::path::Path::new(log))?, 60.0)?;
    std::fs::write(out, nemo_capi::replay_frames_text(&log))?;
    Ok(())
}
