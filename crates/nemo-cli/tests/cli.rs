//! The `nemo` binary end to end, on real clips from `../shared/data` (unpacked by
//! `scripts/setup.sh` into `.cache/motion`, or wherever `NEMO_DATA` points).

use std::path::{Path, PathBuf};
use std::process::Command;

fn data_dir() -> PathBuf {
    let dir = std::env::var_os("NEMO_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.cache/motion"));
    assert!(dir.join("splits.json").exists(), "no motion data at {}: run scripts/setup.sh (it unpacks ../shared/data) or set NEMO_DATA", dir.display());
    dir
}

fn nemo() -> Command {
    Command::new(env!("CARGO_BIN_EXE_nemo"))
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("nemo-cli-{}-{name}", std::process::id()))
}

#[test]
fn nemo_prepare_writes_a_readable_file() {
    let out = temp("prepared.safetensors");
    let status = nemo()
        .args(["prepare", "--data"])
        .arg(data_dir())
        .args(["--split", "test", "--limit", "3", "--out"])
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("cannot run nemo: {e}"));
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let bytes = std::fs::read(&out).unwrap_or_else(|e| panic!("{e}"));
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap_or_else(|e| panic!("{e}"));
    let frames = st.tensor("features_mc").map(|t| t.shape()[0]).unwrap_or(0);
    assert!(frames > 0);
    for (name, shape) in [("features_ht", vec![frames, 5, 18]), ("local_rot6d", vec![frames, 22, 6]), ("visible_ht", vec![frames, 2]), ("clip_offsets", vec![4])] {
        assert_eq!(st.tensor(name).map(|t| t.shape().to_vec()).ok(), Some(shape), "{name}");
    }
    let _ = std::fs::remove_file(out);
}

#[test]
fn render_skeleton_writes_a_png_and_rejects_a_frame_past_the_end() {
    let clip = data_dir().join("cmu/walk-run-jump/07_12.bvh");
    let out = temp("frame.png");
    let ok = nemo().arg("render-skeleton").arg(&clip).args(["--frame", "30", "--out"]).arg(&out).output().unwrap_or_else(|e| panic!("{e}"));
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let png = std::fs::read(&out).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(&png[1..4], b"PNG");
    let past = nemo().arg("render-skeleton").arg(&clip).args(["--frame", "100000", "--out"]).arg(&out).output().unwrap_or_else(|e| panic!("{e}"));
    assert!(!past.status.success());
    let stderr = String::from_utf8_lossy(&past.stderr);
    assert!(stderr.contains("07_12.bvh") && stderr.contains("past the clip's end"), "{stderr}");
    let _ = std::fs::remove_file(out);
}

#[test]
fn prepare_names_the_file_and_line_of_a_broken_clip() {
    let dir = temp("broken");
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("splits.json"), r#"{"bad.bvh": "train"}"#).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("bad.bvh"), "HIERARCHY\nROOT hip\n{\n  OFFSET 0 0 zero\n").unwrap_or_else(|e| panic!("{e}"));
    let out = nemo().args(["prepare", "--split", "train", "--data"]).arg(&dir).arg("--out").arg(dir.join("x.safetensors")).output().unwrap_or_else(|e| panic!("{e}"));
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.bvh:4:") && stderr.contains("OFFSET of joint 'hip' z"), "{stderr}");
    let _ = std::fs::remove_dir_all(dir);
}
