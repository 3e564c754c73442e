//! `nemo live --listen` on loopback: malformed datagrams are counted and the stream goes on, a
//! missing OSC receiver is counted and changes nothing, and the counters come out at the end.
//! (Against a real OSC implementation: python/tests/test_live_osc.py.)

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A loopback port nobody is bound to (bound once by the OS, then released).
fn free_port() -> u16 {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    s.local_addr().map(|a| a.port()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn malformed_datagrams_and_a_missing_receiver_are_counted_not_fatal() {
    let (listen, osc) = (free_port(), free_port());
    let stats = std::env::temp_dir().join(format!("nemo-live-{}.json", std::process::id()));
    let child = Command::new(env!("CARGO_BIN_EXE_nemo"))
        .args(["live", "--weights"])
        .arg(root().join("weights/nemo.pt"))
        .args(["--listen", &format!("127.0.0.1:{listen}"), "--osc", &format!("127.0.0.1:{osc}"), "--seconds", "4"])
        .args(["--status-every", "1", "--stats-json"])
        .arg(&stats)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    std::thread::sleep(Duration::from_millis(800)); // the model loads, the socket binds
    let demo = std::fs::read_to_string(root().join("demo/walk-mc.nemolog")).unwrap_or_else(|e| panic!("{e}"));
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    let mut garbage = 0;
    for (k, line) in demo.lines().skip(1).take(120).enumerate() {
        sender.send_to(line.as_bytes(), ("127.0.0.1", listen)).unwrap_or_else(|e| panic!("{e}"));
        if k % 25 == 0 {
            sender.send_to(b"\xff\xfe not a frame", ("127.0.0.1", listen)).unwrap_or_else(|e| panic!("{e}"));
            garbage += 1;
        }
        std::thread::sleep(Duration::from_millis(16));
    }
    let out = child.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert!(stdout.contains("stopped:"), "{stdout}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}: {stdout}"));
    let _ = std::fs::remove_file(&stats);
    assert_eq!(json["malformed"], garbage, "{json}");
    assert_eq!(json["packets"], 120 + garbage, "{json}");
    // 120 frames at 60 Hz: all but the last instant come out, garbage or not.
    let frames = json["frames_out"].as_u64().unwrap_or_default();
    assert!((118..=120).contains(&frames), "{json}");
}
