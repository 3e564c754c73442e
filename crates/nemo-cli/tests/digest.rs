//! Reproducibility: `nemo run --digest` over each demo log must print the digest recorded in
//! `tests/golden/digests.json`, on 1 and 2 threads, in whichever profile runs the test (CI
//! runs it in release; `cargo test -p nemo-cli --test digest` checks debug against the same
//! record). With `nemo run --fit` present, the fit-on digest is checked too. A change of
//! numerics thus shows here; when it is deliberate, `NEMO_BLESS=1` re-records the digests.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn digest(log: &str, threads: usize, fit: Option<&str>, extra: &[&str]) -> String {
    let out = std::env::temp_dir().join(format!("nemo-digest-{}-{log}-{threads}.jsonl", std::process::id()));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_nemo"));
    cmd.arg("run").arg("--weights").arg(root().join("weights/nemo.pt"));
    cmd.arg("--log").arg(root().join("demo").join(log)).arg("--out").arg(&out);
    cmd.args(["--digest", "--threads", &threads.to_string()]);
    if let Some(mode) = fit {
        cmd.args(["--fit", mode]);
    }
    cmd.args(extra);
    let run = cmd.output().unwrap_or_else(|e| panic!("cannot run nemo: {e}"));
    let _ = std::fs::remove_file(&out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{log}: {}", String::from_utf8_lossy(&run.stderr));
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("digest: "))
        .and_then(|l| l.split_whitespace().next())
        .unwrap_or_else(|| panic!("{log}: no digest line in\n{stdout}"))
        .to_string()
}

/// Whether this binary has `nemo run --fit` (the refinement; absent before nemo-fit).
fn has_fit() -> bool {
    let help = Command::new(env!("CARGO_BIN_EXE_nemo")).args(["run", "--help"]).output();
    help.is_ok_and(|h| String::from_utf8_lossy(&h.stdout).contains("--fit"))
}

#[test]
fn demo_digests_are_the_recorded_ones_on_1_and_2_threads() {
    let record = root().join("tests/golden/digests.json");
    let mut modes: Vec<(&str, Option<&str>, &[&str])> = vec![("f32", None, &[])];
    if has_fit() {
        // The network alone as a session shows it (smoothed, a returning arm eased), with the
        // easing only, and as it is (the network's own bits), then the network refined onto
        // the headset (the paper's mode).
        modes = vec![
            ("f32", Some("none"), &[]),
            ("f32 no-smoothing", Some("none"), &["--smoothing", "0"]),
            ("f32 network", Some("none"), &["--smoothing", "0", "--reentry-easing", "0"]),
            ("fit-auto", Some("auto"), &[]),
        ];
    }
    let mut got: BTreeMap<String, String> = BTreeMap::new();
    for log in ["walk-ht.nemolog", "walk-mc.nemolog"] {
        for (name, fit, extra) in &modes {
            let one = digest(log, 1, *fit, extra);
            let two = digest(log, 2, *fit, extra);
            assert_eq!(one, two, "{log} {name}: 2 threads give other bits than 1");
            got.insert(format!("{log} {name}"), one);
        }
    }
    if std::env::var("NEMO_BLESS").is_ok_and(|v| v == "1") {
        let json = serde_json::json!({"format": "nemo-run-digests", "version": 1, "fnv1a64": got});
        std::fs::write(&record, serde_json::to_string_pretty(&json).unwrap_or_default() + "\n")
            .unwrap_or_else(|e| panic!("{}: {e}", record.display()));
    }
    let text = std::fs::read_to_string(&record)
        .unwrap_or_else(|e| panic!("{}: {e} (NEMO_BLESS=1 records it)", record.display()));
    let want: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", record.display()));
    for (key, digest) in &got {
        assert_eq!(
            want["fnv1a64"][key].as_str(),
            Some(digest.as_str()),
            "{key}: the outputs' bits changed (deliberately? NEMO_BLESS=1 re-records {})",
            record.display()
        );
    }
}
