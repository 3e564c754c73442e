//! A headset app on loopback: a `.nemolog` resampled to RATE Hz and sent as one frame line per
//! UDP datagram in real time, looped for SECONDS (times keep increasing across loops), with a
//! malformed datagram every GARBAGE_EVERY frames if asked. What `nemo live --listen` and the
//! latency benchmark (scripts/bench_live.sh) are fed with.
//!
//! `cargo run --release -p nemo-avatar --example stream_log -- LOG HOST:PORT [RATE] [SECONDS] [GARBAGE_EVERY]`

use std::net::UdpSocket;
use std::time::{Duration, Instant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(path), Some(to)) = (args.get(1), args.get(2)) else {
        return Err("usage: stream_log LOG HOST:PORT [RATE] [SECONDS] [GARBAGE_EVERY]".into());
    };
    let rate: f64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(90.0);
    let seconds: f64 = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(10.0);
    let garbage_every: usize = args.get(5).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let log = nemo_core::log::read_log(std::path::Path::new(path))?;
    let log = nemo_core::log::resample(&log, rate)?;
    let mut lines: Vec<String> = nemo_core::log::log_to_string(&log).lines().skip(1).map(str::to_string).collect();
    lines.retain(|l| !l.trim().is_empty());
    let period = log.duration_s() + 1.0 / rate;
    let socket = UdpSocket::bind("0.0.0.0:0")?;
    let started = Instant::now();
    let (mut sent, mut garbage) = (0usize, 0usize);
    'outer: for repeat in 0.. {
        for (frame, line) in log.frames.iter().zip(&lines) {
            let t = frame.time_s + repeat as f64 * period;
            if t - log.frames[0].time_s > seconds {
                break 'outer;
            }
            let due = Duration::from_secs_f64(t - log.frames[0].time_s);
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
            let mut v: serde_json::Value = serde_json::from_str(line)?;
            v["t"] = serde_json::json!(t);
            v.as_object_mut().map(|o| o.remove("gt"));
            socket.send_to(v.to_string().as_bytes(), to)?;
            sent += 1;
            if garbage_every > 0 && sent % garbage_every == 0 {
                socket.send_to(b"{\"t\": not a frame", to)?;
                garbage += 1;
            }
        }
    }
    println!(
        "sent {sent} frames at {rate} Hz ({garbage} malformed) to {to} in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
