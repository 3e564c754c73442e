//! Replay a `.nemolog` over UDP in real time, one frame line per datagram, as a headset app
//! would stream it: `cargo run --release -p nemo-viewer --example send_log -- demo/walk-ht.nemolog 127.0.0.1:9000 [speed]`
//! (then `nemo-viewer --listen 127.0.0.1:9000`). Frames keep the log's own timestamps and rate.

use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(path), Some(to)) = (args.get(1), args.get(2)) else {
        anyhow::bail!("usage: send_log FILE.nemolog HOST:PORT [speed]");
    };
    let speed: f64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1.0);
    anyhow::ensure!(speed > 0.0 && speed.is_finite(), "speed must be positive, got {speed}");
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    // Validate the whole log first so a bad file is reported here, not as malformed packets.
    let log = nemo_core::log::parse_log(&text, path)?;
    let socket = UdpSocket::bind("0.0.0.0:0")?;
    let started = Instant::now();
    let t0 = log.frames.first().map(|f| f.time_s).unwrap_or(0.0);
    let lines = text.lines().skip(1).filter(|l| !l.trim().is_empty());
    for (frame, line) in log.frames.iter().zip(lines) {
        let due = Duration::from_secs_f64((frame.time_s - t0) / speed);
        if let Some(wait) = due.checked_sub(started.elapsed()) {
            std::thread::sleep(wait);
        }
        socket.send_to(line.as_bytes(), to)?;
    }
    println!("sent {} frames to {to} in {:.1} s", log.frames.len(), started.elapsed().as_secs_f64());
    Ok(())
}
