//! A C program compiled here (`tests/c/replay.c`, gcc) links the library and replays each demo
//! log through the C ABI: its digest of every body must be the one `nemo run --digest`
//! records (`tests/golden/digests.json`), with the network alone and with the fit — bit for
//! bit — and the bad calls it makes must be refused with messages. Then the same program
//! under AddressSanitizer.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// target/<profile>/deps: where cargo put libnemo_capi.{so,a} for this test (`cargo build`
/// also copies them up to target/<profile>).
fn lib_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_else(|e| panic!("{e}"));
    exe.parent().map(Path::to_path_buf).unwrap_or_else(|| panic!("no target dir"))
}

/// The log resampled to 60 Hz as the C program reads it; Rust's shortest round-trip decimals,
/// which strtof/strtod read back to the same bits.
fn frames_file(log: &str) -> PathBuf {
    let log = nemo_core::log::read_log(&root().join("demo").join(log)).unwrap_or_else(|e| panic!("{e}"));
    let log = nemo_core::log::resample(&log, 60.0).unwrap_or_else(|e| panic!("{e}"));
    let text = nemo_capi::replay_frames_text(&log);
    let path = std::env::temp_dir().join(format!(
        "nemo-capi-{}-{}.txt",
        std::process::id(),
        log.header.scenario.as_deref().unwrap_or("x")
    ));
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
    path
}

fn compile(out: &Path, extra: &[&str]) {
    let lib = lib_dir();
    let status = Command::new("cc")
        .args(extra)
        .arg("-O1")
        .arg("-Wall")
        .arg("-Werror")
        .arg(format!("-I{}", Path::new(env!("CARGO_MANIFEST_DIR")).join("include").display()))
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/replay.c"))
        .arg(format!("-L{}", lib.display()))
        .arg("-lnemo_capi")
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-o")
        .arg(out)
        .status()
        .unwrap_or_else(|e| panic!("cc: {e}"));
    assert!(status.success(), "cc {extra:?} failed");
}

fn golden() -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(root().join("tests/golden/digests.json")).unwrap_or_else(|e| panic!("{e}"));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    serde_json::from_value(v["fnv1a64"].clone()).unwrap_or_else(|e| panic!("{e}"))
}

/// `shown`: the re-entry easing's frames and the smoothing's strength (the session's defaults
/// when `None`).
fn replay(program: &Path, frames: &Path, fit: u32, shown: Option<(u32, f32)>) -> String {
    // The program finds the library by its rpath (this test's deps folder). cargo's
    // LD_LIBRARY_PATH would come first and can name target/<profile>, where an older
    // `cargo build` may have left a stale copy.
    let out = Command::new(program)
        .env_remove("LD_LIBRARY_PATH")
        .arg(root().join("weights/nemo.pt"))
        .arg(frames)
        .arg(fit.to_string())
        .args(shown.iter().flat_map(|(easing, smoothing)| [easing.to_string(), smoothing.to_string()]))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{}: {stdout}\n{}", program.display(), String::from_utf8_lossy(&out.stderr));
    assert_eq!(stdout.matches("refused as expected").count(), 8, "{stdout}");
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("digest: "))
        .and_then(|d| d.split(' ').next())
        .unwrap_or_default()
        .to_string()
}

#[test]
fn a_c_program_reproduces_nemo_runs_digests_and_is_clean_under_asan() {
    let golden = golden();
    let program = std::env::temp_dir().join(format!("nemo-capi-replay-{}", std::process::id()));
    compile(&program, &[]);
    for (log, scenario) in [("walk-ht.nemolog", "ht"), ("walk-mc.nemolog", "mc")] {
        let frames = frames_file(log);
        assert_eq!(replay(&program, &frames, 0, None), golden[&format!("{log} f32")], "{log} {scenario}, fit none");
        assert_eq!(
            replay(&program, &frames, 0, Some((5, 0.0))),
            golden[&format!("{log} f32 no-smoothing")],
            "{log} {scenario}, fit none, no smoothing"
        );
        assert_eq!(
            replay(&program, &frames, 0, Some((0, 0.0))),
            golden[&format!("{log} f32 network")],
            "{log} {scenario}, fit none, neither smoothing nor easing: the network's own body"
        );
        assert_eq!(
            replay(&program, &frames, 3, None),
            golden[&format!("{log} fit-auto")],
            "{log} {scenario}, fit auto"
        );
        let _ = std::fs::remove_file(frames);
    }
    // AddressSanitizer on the C side (the Rust library is not instrumented): out-of-bounds
    // writes into the caller's structs, leaks of the handles, use after free of the model.
    let asan = std::env::temp_dir().join(format!("nemo-capi-replay-asan-{}", std::process::id()));
    compile(&asan, &["-fsanitize=address", "-fno-omit-frame-pointer", "-g"]);
    let frames = frames_file("walk-ht.nemolog");
    assert_eq!(replay(&asan, &frames, 3, None), golden["walk-ht.nemolog fit-auto"], "under ASan");
    let _ = std::fs::remove_file(frames);
    let _ = std::fs::remove_file(program);
    let _ = std::fs::remove_file(asan);
}
