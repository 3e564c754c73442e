//! The `nemo` binary end to end, on real clips from `../shared/data` (unpacked by
//! `scripts/setup.sh` into `.cache/motion`, or wherever `NEMO_DATA` points).

use std::path::{Path, PathBuf};
use std::process::Command;

fn data_dir() -> PathBuf {
    let dir = std::env::var_os("NEMO_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../.cache/motion"));
    assert!(
        dir.join("splits.json").exists(),
        "no motion data at {}: run scripts/setup.sh (it unpacks ../shared/data) or set NEMO_DATA",
        dir.display()
    );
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
    for (name, shape) in [
        ("features_ht", vec![frames, 5, 18]),
        ("local_rot6d", vec![frames, 22, 6]),
        ("visible_ht", vec![frames, 2]),
        ("clip_offsets", vec![4]),
    ] {
        assert_eq!(st.tensor(name).map(|t| t.shape().to_vec()).ok(), Some(shape), "{name}");
    }
    let _ = std::fs::remove_file(out);
}

#[test]
fn render_skeleton_writes_a_png_and_rejects_a_frame_past_the_end() {
    let clip = data_dir().join("cmu/walk-run-jump/07_12.bvh");
    let out = temp("frame.png");
    let ok = nemo()
        .arg("render-skeleton")
        .arg(&clip)
        .args(["--frame", "30", "--out"])
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let png = std::fs::read(&out).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(&png[1..4], b"PNG");
    let past = nemo()
        .arg("render-skeleton")
        .arg(&clip)
        .args(["--frame", "100000", "--out"])
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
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
    std::fs::write(dir.join("bad.bvh"), "HIERARCHY\nROOT hip\n{\n  OFFSET 0 0 zero\n")
        .unwrap_or_else(|e| panic!("{e}"));
    let out = nemo()
        .args(["prepare", "--split", "train", "--data"])
        .arg(&dir)
        .arg("--out")
        .arg(dir.join("x.safetensors"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.bvh:4:") && stderr.contains("OFFSET of joint 'hip' z"), "{stderr}");
    let _ = std::fs::remove_dir_all(dir);
}

fn write_log_with(name: &str, text: &str) -> PathBuf {
    let path = temp(name);
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
    path
}

/// A valid three-frame log from a real clip, as text lines.
fn real_log_lines(case: &str) -> Vec<String> {
    let out = temp(&format!("{case}-source.nemolog"));
    let clip = data_dir().join("cmu/walk-run-jump/07_01.bvh");
    let made = nemo()
        .args(["log", "from-bvh"])
        .arg(&clip)
        .args(["--scenario", "mc", "--duration-s", "0.05", "--out"])
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let text = std::fs::read_to_string(&out).unwrap_or_else(|e| panic!("{e}"));
    let _ = std::fs::remove_file(out);
    text.lines().map(str::to_string).collect()
}

/// `nemo log info` on a log whose line `n` (1-based) is replaced: fails, naming file and line.
fn info_fails(case: &str, n: usize, edit: impl Fn(&str) -> String, expect: &str) {
    let lines = real_log_lines(case);
    let text: String =
        lines.iter().enumerate().map(|(i, l)| if i + 1 == n { edit(l) } else { l.clone() } + "\n").collect();
    let path = write_log_with(&format!("{case}.nemolog"), &text);
    let out = nemo().args(["log", "info"]).arg(&path).output().unwrap_or_else(|e| panic!("{e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{case}: accepted");
    assert!(stderr.contains(&format!("{}:{n}:", path.display())), "{case}: {stderr}");
    assert!(stderr.contains(expect), "{case}: {stderr}");
    let _ = std::fs::remove_file(path);
}

#[test]
fn log_info_describes_the_demo_log() {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../demo/walk-ht.nemolog");
    let out = nemo().args(["log", "info"]).arg(&demo).output().unwrap_or_else(|e| panic!("{e}"));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    for want in ["frames: 1224", "duration: 20.383 s", "rate: 60.000 Hz", "ground truth: yes", "scenario: ht"] {
        assert!(text.contains(want), "missing '{want}' in:\n{text}");
    }
}

#[test]
fn log_info_rejects_malformed_json() {
    info_fails("malformed", 3, |l| l[..l.len() / 3].to_string(), "EOF");
}

#[test]
fn log_info_rejects_nan() {
    info_fails("nan", 2, |l| l.replacen("\"t\":0.0", "\"t\":NaN", 1), "NaN");
}

#[test]
fn log_info_rejects_an_infinite_number() {
    info_fails("inf", 2, |l| l.replacen("\"t\":0.0", "\"t\":1e999", 1), "out of range");
}

/// The line with its first quaternion (the head's) replaced by `q`.
fn with_head_q(line: &str, q: &str) -> String {
    let i = line.find("\"q\":[").map_or(0, |i| i + 5);
    let j = i + line[i..].find(']').unwrap_or(0);
    format!("{}{q}{}", &line[..i], &line[j..])
}

#[test]
fn log_info_rejects_a_zero_quaternion() {
    info_fails("zero-q", 3, |l| with_head_q(l, "0,0,0,0"), "head.q: not a unit quaternion");
}

#[test]
fn log_info_rejects_a_non_unit_quaternion() {
    info_fails("scaled-q", 3, |l| with_head_q(l, "0,0,0,2"), "not a unit quaternion (norm 2");
}

#[test]
fn log_info_rejects_time_going_backwards() {
    info_fails(
        "backwards",
        4,
        |l| {
            let i = l.find("\"t\":").map_or(0, |i| i + 4);
            let j = i + l[i..].find(',').unwrap_or(0);
            format!("{}0.001{}", &l[..i], &l[j..])
        },
        "t: time goes backwards",
    );
}

#[test]
fn log_info_rejects_a_missing_field() {
    info_fails("missing", 2, |l| l.replacen("\"head\":", "\"hed\":", 1), "unknown field `hed`");
}

#[test]
fn log_info_rejects_an_empty_file() {
    let path = write_log_with("empty.nemolog", "");
    let out = nemo().args(["log", "info"]).arg(&path).output().unwrap_or_else(|e| panic!("{e}"));
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("{}:1: empty file", path.display())), "{stderr}");
}

#[test]
fn log_info_rejects_a_truncated_last_line() {
    let lines = real_log_lines("truncated");
    let mut text: String = lines.iter().map(|l| l.clone() + "\n").collect();
    text.truncate(text.len() - 25);
    let path = write_log_with("truncated.nemolog", &text);
    let out = nemo().args(["log", "info"]).arg(&path).output().unwrap_or_else(|e| panic!("{e}"));
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("{}:{}: truncated last line", path.display(), lines.len())), "{stderr}");
}

fn weights() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../weights/nemo.pt")
}

#[test]
fn bench_writes_its_medians_for_threads_batches_and_bf16() {
    for (extra, batch) in [(vec!["--threads", "2", "--phases"], 1), (vec!["--batch", "3", "--bf16"], 3)] {
        let json = temp(&format!("bench-{batch}.json"));
        let out = nemo()
            .args(["bench", "--weights"])
            .arg(weights())
            .args(["--frames", "20"])
            .args(&extra)
            .arg("--json")
            .arg(&json)
            .output()
            .unwrap_or_else(|e| panic!("cannot run nemo: {e}"));
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = std::fs::read_to_string(&json).unwrap_or_else(|e| panic!("{e}"));
        let v: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
        for key in ["step_us_median", "floor_us", "sequential_floor_us", "frames"] {
            assert!(v[key].as_f64().is_some_and(|x| x > 0.0), "{key} in {text}");
        }
        assert_eq!(v["batch"].as_u64(), Some(batch));
        // Products one after another can be no faster than the larger of the two totals.
        let (seq, floor) = (v["sequential_floor_us"].as_f64(), v["floor_us"].as_f64());
        assert!(
            seq.zip(floor).is_some_and(|(s, f)| s >= f * (1.0 - 1e-9)),
            "in-sequence floor below the floor: {text}"
        );
        // With --phases, every phase of the frame with its time and its products' floor, which
        // add up to the in-sequence floor.
        if extra.contains(&"--phases") {
            let phases = v["phases"].as_array().unwrap_or_else(|| panic!("no phases in {text}"));
            let names: Vec<&str> = phases.iter().filter_map(|p| p["phase"].as_str()).collect();
            assert_eq!(names.first(), Some(&"embedding"));
            assert_eq!(names.last(), Some(&"decoder"));
            assert_eq!(names.len(), 10);
            assert!(phases.iter().all(|p| p["us_median"].as_f64().is_some_and(|us| us > 0.0)), "{text}");
            let floors: f64 = phases.iter().filter_map(|p| p["floor_us"].as_f64()).sum();
            assert!(seq.is_some_and(|s| (floors - s).abs() <= 1e-6 * s), "{floors} against {text}");
        } else {
            assert!(v.get("phases").is_none(), "{text}");
        }
    }
}

#[test]
fn bench_refuses_zero_threads() {
    let out = nemo()
        .args(["bench", "--weights"])
        .arg(weights())
        .args(["--threads", "0"])
        .output()
        .unwrap_or_else(|e| panic!("cannot run nemo: {e}"));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--threads and --batch must be at least 1"));
}

/// Output into a pipe closed by its reader (`nemo bench | head -1`) ends nemo quietly (SIGPIPE,
/// as other tools), not with a panic on the next print.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_nemo_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    let mut child = nemo()
        .args(["bench", "--weights"])
        .arg(weights())
        .args(["--frames", "5"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run nemo: {e}"));
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    // SIGPIPE is 13 on Linux and macOS.
    assert_eq!(out.status.signal(), Some(13), "{:?}: {stderr}", out.status);
}
