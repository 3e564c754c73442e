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

/// `nemo run --weights W --log L --out O` and then `extra`.
fn nemo_run(weights: &Path, log: &Path, out: &Path, extra: &[&std::ffi::OsStr]) -> std::process::Output {
    let mut args: Vec<&std::ffi::OsStr> = vec![
        "run".as_ref(),
        "--weights".as_ref(),
        weights.as_os_str(),
        "--log".as_ref(),
        log.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ];
    args.extend_from_slice(extra);
    nemo(&args)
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
        // Avatars are nemo-avatar's input: crates/nemo-avatar/tests/bad_gltf.rs runs them through it.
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
            _ => nemo_run(&file, &demo, &out, &[]),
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
    let run = nemo_run(&weights, &demo, &out, &["--threads".as_ref(), "0".as_ref()]);
    let _ = std::fs::remove_file(&out);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("0 threads"), "{}", String::from_utf8_lossy(&run.stderr));
}

/// `nemo run` on `log` with the shipped weights and `--json`: (success, stdout+stderr, JSON).
fn run_with_json(log: &Path, tag: &str) -> (bool, String, Option<serde_json::Value>) {
    run_with_json_weights(log, &root().join("weights/nemo.safetensors"), tag)
}

fn run_with_json_weights(log: &Path, weights: &Path, tag: &str) -> (bool, String, Option<serde_json::Value>) {
    let dir = std::env::temp_dir();
    let (out, json) = (
        dir.join(format!("nemo-{tag}-{}.jsonl", std::process::id())),
        dir.join(format!("nemo-{tag}-{}.json", std::process::id())),
    );
    let run = nemo_run(weights, log, &out, &["--fit".as_ref(), "none".as_ref(), "--json".as_ref(), json.as_os_str()]);
    let text = format!("{}{}", String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    let value = std::fs::read_to_string(&json).ok().and_then(|t| serde_json::from_str(&t).ok());
    let _ = (std::fs::remove_file(out), std::fs::remove_file(json));
    (run.status.success(), text, value)
}

#[test]
fn run_reports_its_fault_counts_and_fails_when_every_frame_was_a_fault() {
    let (ok, text, json) = run_with_json(&root().join("demo/walk-mc.nemolog"), "faults-demo");
    assert!(ok, "{text}");
    assert!(text.contains("faults: 0 held frames"), "{text}");
    let json = json.unwrap_or_else(|| panic!("no JSON: {text}"));
    assert_eq!(json["faults"]["held_frames"], 0, "{json}");
    assert_eq!(json["faults"]["bad_outputs"], 0, "{json}");
    assert!(json["metrics"]["mpjpe_cm"].as_f64().is_some_and(|m| m < 10.0), "{json}");

    // Finite weights the loader accepts, but one so large (3e38, within bf16's range) that
    // every output overflows: each frame keeps the rest pose and restarts, and the run fails.
    let weights = patched_weights("decoder.0.weight", 0, 3.0e38);
    let (ok, text, json) = run_with_json_weights(&root().join("demo/walk-mc.nemolog"), &weights, "faults-huge");
    let _ = std::fs::remove_file(&weights);
    assert!(!ok, "a run whose every frame is a fault must fail: {text}");
    assert!(text.contains("output frames was a fault"), "{text}");
    let frames = json.as_ref().map(|j| j["frames"].clone());
    assert_eq!(json.map(|j| j["faults"]["bad_outputs"].clone()), frames, "{text}");
}

/// The shipped safetensors with one f32 of `tensor` set to `value`, in a temporary file.
fn patched_weights(tensor: &str, element: usize, value: f32) -> PathBuf {
    let mut bytes = std::fs::read(root().join("weights/nemo.safetensors")).unwrap_or_else(|e| panic!("{e}"));
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap_or_default()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap_or_else(|e| panic!("{e}"));
    let start = header[tensor]["data_offsets"][0].as_u64().unwrap_or_else(|| panic!("no {tensor}")) as usize;
    let at = 8 + n + start + 4 * element;
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
    let path = std::env::temp_dir().join(format!("nemo-patched-{}-{tensor}.safetensors", std::process::id()));
    std::fs::write(&path, bytes).unwrap_or_else(|e| panic!("{e}"));
    path
}

/// `nemo run --out X.glb|.bvh` on inputs it cannot export: an avatar the retargeter refuses,
/// an unwritable path, an unknown extension — each an error naming it, and no file left.
#[test]
fn exports_that_cannot_be_made_are_errors_naming_what_and_leave_nothing() {
    let dir = std::env::temp_dir().join(format!("nemo-export-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let (weights, log) = (root().join("weights/nemo.pt"), root().join("demo/walk-mc.nemolog"));
    let run = |out: &Path, extra: &[&std::ffi::OsStr]| {
        let o = nemo_run(&weights, &log, out, extra);
        (o.status.success(), format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr)))
    };
    let avatar = root().join("tests/bad-input/gltf/not_a_humanoid.glb");
    let out = dir.join("body.glb");
    let (ok, text) = run(&out, &["--avatar".as_ref(), avatar.as_os_str()]);
    assert!(!ok && text.contains("not_a_humanoid.glb"), "{text}");
    assert!(!out.exists());
    let unwritable = dir.join("no/such/dir/body.bvh");
    let (ok, text) = run(&unwritable, &[]);
    assert!(!ok && text.contains(&unwritable.display().to_string()) && text.contains("cannot write"), "{text}");
    let (ok, text) = run(&dir.join("body.fbx"), &[]);
    assert!(!ok && text.contains("unknown output format '.fbx'"), "{text}");
    let (ok, text) = run(&dir.join("body.bvh"), &["--with-ground-truth".as_ref()]);
    assert!(!ok && text.contains("--with-ground-truth"), "{text}");
    assert_eq!(std::fs::read_dir(&dir).map(|d| d.count()).unwrap_or(1), 0, "files were left behind");
    let _ = std::fs::remove_dir_all(&dir);
}
