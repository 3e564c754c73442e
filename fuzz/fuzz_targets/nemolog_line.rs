//! One frame line of any content after a valid header (what a recorder or a UDP sender
//! writes per frame), read, then resampled to 60 Hz.
#![no_main]

use libfuzzer_sys::fuzz_target;

const HEADER: &str = r#"{"format":"nemolog","version":1,"units":"m","frame":"openxr-stage","source":"fuzz"}"#;
const FIRST: &str = r#"{"t":0.0,"head":{"p":[0,1.6,0],"q":[0,0,0,1]},"left":null,"right":null}"#;

fuzz_target!(|data: &[u8]| {
    let Ok(line) = std::str::from_utf8(data) else {
        return;
    };
    let text = format!("{HEADER}\n{FIRST}\n{line}\n");
    if let Ok(log) = nemo_core::log::parse_log(&text, "fuzz.nemolog") {
        let _ = nemo_core::log::resample(&log, 60.0);
    }
});
