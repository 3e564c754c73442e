//! Live input: one `.nemolog` frame line per UDP datagram, at any rate, through
//! `nemo_core::log::OnlineResampler` to 60 Hz. A non-blocking socket polled once per UI frame:
//! no thread, and nothing a sender does — garbage, oversized or out-of-order packets — can do
//! more than bump a counter.

use std::net::{SocketAddr, UdpSocket};

use nemo_core::log::{OnlineResampler, ResampledFrame, parse_frame_line};

/// The largest datagram read; longer ones are cut by the OS and then fail to parse.
pub const MAX_DATAGRAM_BYTES: usize = 64 * 1024;

/// Counters shown in the viewer.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LiveStats {
    pub packets: u64,
    pub malformed: u64,
    pub out_of_order: u64,
    pub restarts: u64,
    pub frames_out: u64,
    /// The latest problem, for the status line.
    pub last_error: Option<String>,
    /// When the latest accepted datagram arrived (what the frames it completed are late by).
    pub last_arrival: Option<std::time::Instant>,
}

/// A bound socket and its resampler.
#[derive(Debug)]
pub struct LiveReceiver {
    socket: UdpSocket,
    resampler: OnlineResampler,
    buffer: Vec<u8>,
    pub stats: LiveStats,
}

impl LiveReceiver {
    pub fn bind(addr: SocketAddr) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(addr)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            resampler: OnlineResampler::default(),
            buffer: vec![0; MAX_DATAGRAM_BYTES],
            stats: LiveStats::default(),
        })
    }

    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Wait up to `timeout` for a datagram, then read every one waiting: the 60 Hz frames they
    /// completed, oldest first (none on a timeout), each with when the datagram that completed
    /// it arrived. For a headless loop; `poll` never waits.
    pub fn wait(&mut self, timeout: std::time::Duration) -> Vec<(ResampledFrame, std::time::Instant)> {
        let mut peek = [0u8; 1];
        let _ = self.socket.set_nonblocking(false);
        let _ = self.socket.set_read_timeout(Some(timeout.max(std::time::Duration::from_micros(100))));
        // `peek_from` blocks until a datagram is there without consuming it.
        let _ = self.socket.peek_from(&mut peek);
        let _ = self.socket.set_nonblocking(true);
        self.read_waiting()
    }

    /// Read every datagram waiting and return the 60 Hz frames they completed, oldest first.
    pub fn poll(&mut self) -> Vec<ResampledFrame> {
        self.read_waiting().into_iter().map(|(f, _)| f).collect()
    }

    fn read_waiting(&mut self) -> Vec<(ResampledFrame, std::time::Instant)> {
        let mut out = Vec::new();
        loop {
            let (n, from) = match self.socket.recv_from(&mut self.buffer) {
                Ok(x) => x,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                Err(e) => {
                    self.stats.last_error = Some(format!("udp: {e}"));
                    break;
                }
            };
            let arrived = std::time::Instant::now();
            self.stats.packets += 1;
            let origin = format!("udp {from} packet {}", self.stats.packets);
            let frame = std::str::from_utf8(&self.buffer[..n])
                .map_err(|e| format!("{origin}: not UTF-8: {e}"))
                .and_then(|text| parse_frame_line(text, &origin).map_err(|e| e.to_string()));
            match frame {
                Ok(frame) => match self.resampler.push(frame.time_s, frame.hmd) {
                    Ok(_) => {
                        self.stats.last_arrival = Some(arrived);
                        out.extend(self.resampler.drain().map(|f| (f, arrived)));
                    }
                    Err(e) => {
                        self.stats.out_of_order += 1;
                        self.stats.last_error = Some(format!("{origin}: {e}"));
                    }
                },
                Err(message) => {
                    self.stats.malformed += 1;
                    self.stats.last_error = Some(message);
                }
            }
        }
        self.stats.restarts = self.resampler.stats().restarts;
        self.stats.frames_out += out.len() as u64;
        out
    }
}
