//! The bad-input corpus (`tests/bad-input/`, written by `make_corpus.py`) through the public
//! API: every bad file is an error that names the file and its line, byte or tensor and the
//! field (the substrings `expected.json` lists), and nothing panics; every good sample — the
//! dialects real writers produce — is read. `crates/nemo-cli/tests/bad_input.rs` does the
//! same through the `nemo` binary.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use nemo_core::bvh::read_bvh;
use nemo_core::log::{read_log, resample};
use nemo_core::model::{HmdNemo, Session, is_finite};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bad-input")
}

fn expected() -> BTreeMap<String, Vec<String>> {
    let path = corpus().join("expected.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (run .venv/bin/python tests/bad-input/make_corpus.py)", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The error the library gives for one corpus file, or `Ok` with what it read.
fn read(path: &Path, kind: &str) -> Result<String, String> {
    match kind {
        "log" | "line" => {
            let log = read_log(path).map_err(|e| e.to_string())?;
            let r = resample(&log, 60.0).map_err(|e| e.to_string())?;
            Ok(format!("{} frames", r.frames.len()))
        }
        "bvh" => read_bvh(path).map(|b| format!("{} frames", b.frame_count())).map_err(|e| e.to_string()),
        "checkpoint" => HmdNemo::load(path).map(|_| "weights".to_string()).map_err(|e| e.to_string()),
        other => panic!("unknown corpus folder {other}"),
    }
}

#[test]
fn every_bad_file_is_a_clear_error_and_none_panics() {
    let expected = expected();
    assert!(expected.len() >= 50, "the corpus has {} files", expected.len());
    let mut failures = Vec::new();
    for (name, wants) in &expected {
        let path = corpus().join(name);
        let kind = name.split('/').next().unwrap_or_default();
        if kind == "gltf" {
            // Avatars are nemo-avatar's input: crates/nemo-avatar/tests/bad_gltf.rs.
            continue;
        }
        match catch_unwind(AssertUnwindSafe(|| read(&path, kind))) {
            Err(_) => failures.push(format!("{name}: PANICKED")),
            Ok(Ok(what)) => failures.push(format!("{name}: accepted ({what})")),
            Ok(Err(message)) => {
                let missing: Vec<&String> = wants.iter().filter(|w| !message.contains(w.as_str())).collect();
                if !missing.is_empty() {
                    failures.push(format!("{name}: error lacks {missing:?}: {message}"));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{} of {} files:\n{}", failures.len(), expected.len(), failures.join("\n"));
}

#[test]
fn the_corpus_on_disk_is_what_the_manifest_lists() {
    let expected = expected();
    for kind in ["log", "line", "bvh", "checkpoint", "gltf"] {
        for entry in std::fs::read_dir(corpus().join(kind)).unwrap_or_else(|e| panic!("{kind}: {e}")) {
            let name = format!("{kind}/{}", entry.unwrap_or_else(|e| panic!("{e}")).file_name().to_string_lossy());
            assert!(expected.contains_key(&name), "{name} is not in expected.json: regenerate the corpus");
        }
    }
}

#[test]
fn what_real_writers_produce_is_read() {
    let good = corpus().join("good");
    for name in ["blender.bvh", "motionbuilder.bvh", "rokoko.bvh", "xsens.bvh"] {
        let bvh = read_bvh(&good.join(name)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((bvh.joints.len(), bvh.frame_count()), (2, 3), "{name}");
        assert!(bvh.world(Some(2)).iter().all(|w| w.position.is_finite()), "{name}");
    }
    let log = read_log(&good.join("windows_3_decimals.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(log.frames.len(), 120);
    assert!(log.frames.iter().all(|f| (f.hmd.head.rotation.length() - 1.0).abs() < 1e-6), "renormalised");
    let model = HmdNemo::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../weights/nemo.pt"))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut session = Session::new(&model);
    for f in &resample(&log, 60.0).unwrap_or_else(|e| panic!("{e}")).frames {
        assert!(is_finite(session.step_at(f.time_s, &f.hmd)));
    }
    assert_eq!(session.faults(), Default::default(), "a good log triggers no fault policy");
}

/// Inputs the fuzzers found (FUZZING.md), kept as they were found: each must be refused, and
/// quickly (the bound is generous: these took seconds before their fix, milliseconds after).
#[test]
fn fuzzer_findings_stay_fixed() {
    let dir = corpus().join("regressions");
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap_or_else(|e| panic!("{e}")).path();
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{e}"));
        let started = std::time::Instant::now();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name.starts_with("gltf") {
            // Avatars: crates/nemo-avatar/tests/bad_gltf.rs.
            continue;
        }
        let result = catch_unwind(AssertUnwindSafe(|| {
            if name.starts_with("pickle") {
                nemo_core::checkpoint::read_state_dict(&bytes).map(|_| ()).map_err(|e| e.to_string())
            } else if name.starts_with("checkpoint") || name.starts_with("safetensors") {
                nemo_core::checkpoint::weights_from_bytes(&bytes, &name).map(|_| ()).map_err(|e| e.to_string())
            } else {
                Err(format!("{name}: no reader for this finding"))
            }
        }));
        let seconds = started.elapsed().as_secs_f64();
        assert!(matches!(result, Ok(Err(_))), "{name}: not refused cleanly");
        println!("{name}: refused in {:.1} ms", seconds * 1e3);
        assert!(seconds < 1.0, "{name}: {seconds:.2} s");
    }
}
