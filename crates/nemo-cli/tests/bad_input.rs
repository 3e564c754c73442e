//! The bad-input corpus (`tests/bad-input/`) through the `nemo` binary: every bad file makes
//! the command fail (exit code ≠ 0) with an error naming the file and what
//! `expected.json` lists (line, byte or tensor, field), and never a panic. The good dialect
//! samples are accepted.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn nemo(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_nemo")).args(args).output().unwrap_or_else(|e| panic!("cannot run nemo: {e}"))
}

#[test]
fn every_bad_file_fails_the_cli_with_a_clear_error() {
    let corpus = root().join("tests/bad-input");
    let text = std::fs::read_to_string(corpus.join("expected.json")).unwrap_or_else(|e| panic!("{e}"));
    let expected: BTreeMap<String, Vec<String>> = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let out = std::env::temp_dir().join(format!("nemo-bad-{}", std::process::id()));
    let demo = root().join("demo/walk-ht.nemolog");
    let mut failures = Vec::new();
    for (name, wants) in expected.iter().filter(|(name, _)| !name.starts_with("gltf/")) {
        // Avatars are the viewer's: crates/nemo-viewer/tests/bad_gltf.rs runs them through it.
        let file = corpus.join(name);
        let run = match name.split('/').next().unwrap_or_default() {
            "log" | "line" => nemo(&["log".as_ref(), "info".as_ref(), file.as_os_str()]),
            "bvh" => nemo(&[
                "render-skeleton".as_ref(),
                file.as_os_str(),
                "--frame".as_ref(),
                "0".as_ref(),
                "--out".as_ref(),
                out.as_os_str(),
            ]),
            _ => nemo(&[
                "run".as_ref(),
                "--weights".as_ref(),
                file.as_os_str(),
                "--log".as_ref(),
                demo.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ]),
        };
        let stderr = String::from_utf8_lossy(&run.stderr);
        if run.status.success() {
            failures.push(format!("{name}: exit code 0"));
        } else if stderr.contains("panicked") || run.status.code().is_none() {
            failures.push(format!("{name}: crashed: {stderr}"));
        } else if let Some(w) = wants.iter().find(|w| !stderr.contains(w.as_str())) {
            failures.push(format!("{name}: stderr lacks {w:?}: {stderr}"));
        }
    }
    let _ = std::fs::remove_file(&out);
    assert!(failures.is_empty(), "{} of {} files:\n{}", failures.len(), expected.len(), failures.join("\n"));
}

#[test]
fn a_log_as_windows_tools_write_it_is_accepted() {
    let file = root().join("tests/bad-input/good/windows_3_decimals.nemolog");
    let run = nemo(&["log".as_ref(), "info".as_ref(), file.as_os_str()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stdout).contains("frames: 120"));
}

#[test]
fn out_of_range_threads_are_an_error() {
    let (weights, demo) = (root().join("weights/nemo.pt"), root().join("demo/walk-ht.nemolog"));
    let out = std::env::temp_dir().join(format!("nemo-threads-{}", std::process::id()));
    let run = nemo(&[
        "run".as_ref(),
        "--weights".as_ref(),
        weights.as_os_str(),
        "--log".as_ref(),
        demo.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--threads".as_ref(),
        "0".as_ref(),
    ]);
    let _ = std::fs::remove_file(&out);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("0 threads"), "{}", String::from_utf8_lossy(&run.stderr));
}
