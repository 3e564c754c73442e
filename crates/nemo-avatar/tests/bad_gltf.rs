//! The glTF part of the bad-input corpus (`tests/bad-input/gltf/`, written by
//! `tests/bad-input/gltf_corpus.py`): every broken avatar is an error that names the file and
//! what is wrong (the substrings `expected.json` lists), through the library (loading, then
//! bone mapping and calibration); none panics, none loops. The same files through the
//! `nemo-viewer` binary: `crates/nemo-viewer/tests/bad_avatar.rs`.
//! The good humanoid loads and retargets.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use nemo_avatar::avatar::Avatar;
use nemo_avatar::retarget::Retargeter;
use nemo_core::skeleton::Skeleton;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-input")
}

fn gltf_cases() -> BTreeMap<String, Vec<String>> {
    let path = corpus().join("expected.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let all: BTreeMap<String, Vec<String>> = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    all.into_iter().filter(|(name, _)| name.starts_with("gltf/")).collect()
}

/// What the viewer does with an avatar before drawing it.
fn load_and_map(path: &Path) -> Result<String, String> {
    let avatar = Avatar::load(path).map_err(|e| e.to_string())?;
    let r = Retargeter::new(&avatar, &Skeleton::neutral()).map_err(|e| e.to_string())?;
    Ok(format!("{} bones, {}", avatar.skeleton.joints.len(), r.map.preset.name()))
}

#[test]
fn every_broken_avatar_is_a_clear_error_and_none_panics() {
    let cases = gltf_cases();
    assert!(cases.len() >= 20, "only {} glTF files in the corpus", cases.len());
    let mut failures = Vec::new();
    for (name, wants) in &cases {
        let path = corpus().join(name);
        let start = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| load_and_map(&path)));
        let took = start.elapsed();
        match result {
            Err(_) => failures.push(format!("{name}: PANICKED")),
            Ok(Ok(what)) => failures.push(format!("{name}: accepted ({what})")),
            Ok(Err(message)) => {
                if let Some(w) = wants.iter().find(|w| !message.contains(w.as_str())) {
                    failures.push(format!("{name}: error lacks {w:?}: {message}"));
                }
            }
        }
        // Bounded work: a small file must not take long whatever it declares.
        if took > Duration::from_secs(2) {
            failures.push(format!("{name}: took {took:?}"));
        }
    }
    assert!(failures.is_empty(), "{} of {} files:\n{}", failures.len(), cases.len(), failures.join("\n"));
}

/// Load, map and pose one frame (hands onto targets, as the viewer does): every skinning
/// matrix must be finite.
fn pose_rest(path: &Path) -> Result<(), String> {
    let avatar = Avatar::load(path).map_err(|e| e.to_string())?;
    let skeleton = Skeleton::neutral();
    let r = Retargeter::new(&avatar, &skeleton).map_err(|e| e.to_string())?;
    let rest = skeleton.rest_positions_m();
    let mut out = nemo_avatar::retarget::SkinPose::default();
    r.pose(&[glam::Quat::IDENTITY; nemo_core::skeleton::JOINT_COUNT], rest[0], &rest, &mut out);
    match out.skinning.iter().all(|m| m.is_finite()) {
        true => Ok(()),
        false => Err("a non-finite skinning matrix".into()),
    }
}

/// Avatars the fuzzer found (FUZZING.md), kept as found, each quickly: `gltf-pose-*` are
/// valid files that crashed when posed and must now pose to finite matrices; the others must
/// be refused.
#[test]
fn fuzzer_findings_stay_fixed() {
    let dir = corpus().join("regressions");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap_or_else(|e| panic!("{e}")).path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if !name.starts_with("gltf") {
            continue;
        }
        seen += 1;
        let start = Instant::now();
        if name.starts_with("gltf-pose") {
            let result = catch_unwind(AssertUnwindSafe(|| pose_rest(&path)));
            assert!(matches!(result, Ok(Ok(()))), "{name}: {result:?}");
        } else {
            let result = catch_unwind(AssertUnwindSafe(|| load_and_map(&path)));
            assert!(matches!(result, Ok(Err(_))), "{name}: not refused cleanly: {result:?}");
        }
        assert!(start.elapsed() < Duration::from_secs(1), "{name}: {:?}", start.elapsed());
    }
    assert!(seen > 0, "no glTF findings in {}", dir.display());
}

#[test]
fn the_good_humanoid_loads_and_maps_every_bone() {
    let path = corpus().join("good/humanoid.glb");
    let avatar = Avatar::load(&path).unwrap_or_else(|e| panic!("{e}"));
    let r = Retargeter::new(&avatar, &Skeleton::neutral()).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.map.bones.iter().all(Option::is_some), "{:?}", r.map.bones);
    assert_eq!(avatar.indices.len(), 3 * 22);
}
