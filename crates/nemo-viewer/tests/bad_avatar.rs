//! The glTF part of the bad-input corpus (`tests/bad-input/gltf/`, `expected.json`) through the
//! `nemo-viewer` binary: every broken avatar makes it exit with an error that names the file and
//! what is wrong, and none crashes it. The library side of the same corpus is
//! `crates/nemo-avatar/tests/bad_gltf.rs`; this half lives here because only this package builds
//! the binary.
#![cfg(feature = "app")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn repo(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(relative)
}

fn gltf_cases() -> BTreeMap<String, Vec<String>> {
    let path = repo("tests/bad-input/expected.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let all: BTreeMap<String, Vec<String>> = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    all.into_iter().filter(|(name, _)| name.starts_with("gltf/")).collect()
}

#[test]
fn every_broken_avatar_fails_the_binary_with_a_clear_error() {
    let out = std::env::temp_dir().join(format!("nemo-viewer-bad-{}.png", std::process::id()));
    let cases = gltf_cases();
    assert!(!cases.is_empty(), "expected.json lists no gltf/ cases");
    let mut failures = Vec::new();
    for (name, wants) in &cases {
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_nemo-viewer"))
            .arg("--avatar")
            .arg(repo("tests/bad-input").join(name))
            .arg("--log")
            .arg(repo("demo/walk-mc.nemolog"))
            .arg("--screenshot")
            .arg(&out)
            .output()
            .unwrap_or_else(|e| panic!("cannot run nemo-viewer: {e}"));
        let stderr = String::from_utf8_lossy(&run.stderr);
        if run.status.success() {
            failures.push(format!("{name}: exit code 0"));
        } else if stderr.contains("panicked") || run.status.code().is_none() {
            failures.push(format!("{name}: crashed: {stderr}"));
        } else if let Some(w) = std::iter::once(name.trim_start_matches("gltf/").to_string())
            .chain(wants.iter().cloned())
            .find(|w| !stderr.contains(w.as_str()))
        {
            failures.push(format!("{name}: stderr lacks {w:?}: {stderr}"));
        }
    }
    let _ = std::fs::remove_file(&out);
    assert!(failures.is_empty(), "{} files:\n{}", failures.len(), failures.join("\n"));
}
