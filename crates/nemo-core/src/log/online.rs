//! Online resampling for live streams: a headset reports at 72, 90 or 120 Hz, or at irregular
//! times (dropped packets, jittery clocks), while `Session::step` assumes 60 Hz frames (its
//! velocity features are differences × 60). [`OnlineResampler`] takes samples one at a time, as
//! they arrive, and hands out 60 Hz [`HmdFrame`]s.
//!
//! **Policy.** Output times are `t0 + k / 60` on the sender's clock (`t0`: the first sample, or
//! the first after a restart). The frame at `t_k` is interpolated between the two input samples
//! around it, exactly as the offline [`resample`](super::resample) does (slerp of rotations,
//! lerp of positions; a hand is tracked only when both neighbours saw it, so no pose is invented
//! across a gap in tracking; an output time that falls on a sample is that sample). So it is
//! emitted when the first sample at or after `t_k` arrives: the added latency is at most one input interval (11.1 ms at 90 Hz, 8.3 ms at 120 Hz, 0 at
//! 60 Hz), and nothing is extrapolated. A 60 Hz input comes out unchanged.
//!
//! Samples whose time does not increase (out of order, duplicated) are dropped and counted; a
//! silence longer than [`OnlineResampler::max_gap_s`] restarts the clock at the next sample
//! (marked [`ResampledFrame::restarted`]) instead of interpolating half a second of motion.
//!
//! [`parse_frame_line`] reads one `.nemolog` frame line — the UDP datagram format of
//! `docs/log-format.md` — with every check the file reader makes.

use std::collections::VecDeque;

use super::read::{LogError, parse_log};
use super::{LogFrame, LogHeader};
use crate::headset::{HmdFrame, Pose6};

/// The rate `Session::step` expects.
pub const SESSION_RATE_HZ: f64 = 60.0;

/// The longest silence interpolated across [s] (the offline resampler's limit, 0.5 s: a few
/// dropped packets are bridged; a longer hole is lost tracking, and a head gliding through it
/// would be invented).
pub const DEFAULT_MAX_GAP_S: f64 = 0.5;

/// Parse one frame line (no header), e.g. a UDP datagram; `origin` names it in errors
/// (`"udp 127.0.0.1:9000 packet 17"`). Trailing newlines are allowed; more than one frame is an
/// error.
pub fn parse_frame_line(line: &str, origin: &str) -> Result<LogFrame, LogError> {
    let line = line.trim_end_matches(['\n', '\r']);
    let err = |message: String| LogError { path: origin.to_string(), line: 1, field: None, message };
    if line.contains('\n') {
        return Err(err("expected one frame line, found several lines".into()));
    }
    if line.trim().is_empty() {
        return Err(err("empty frame line".into()));
    }
    // The file reader owns every check of a frame; a one-frame log in memory reuses it whole.
    let header = serde_json::to_string(&LogHeader::new("stream", None, None))
        .map_err(|e| err(format!("cannot build the stream header: {e}")))?;
    let text = format!("{header}\n{line}\n");
    let mut log = parse_log(&text, origin).map_err(|e| LogError { line: 1, ..e })?;
    match log.frames.pop() {
        Some(frame) if log.frames.is_empty() => Ok(frame),
        _ => Err(err("expected exactly one frame".into())),
    }
}

/// One 60 Hz output frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResampledFrame {
    /// Output time on the sender's clock [s].
    pub time_s: f64,
    pub hmd: HmdFrame,
    /// The first frame after a start or a silence longer than `max_gap_s`: the motion does not
    /// continue from the previous frame (an engine may reset its session).
    pub restarted: bool,
}

/// Why a sample was not used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Rejected {
    #[error("time {time_s} s is not finite")]
    NonFiniteTime { time_s: f64 },
    #[error("out of order: {time_s} s arrived after {latest_s} s")]
    OutOfOrder { time_s: f64, latest_s: f64 },
}

/// Counters since construction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ResamplerStats {
    pub accepted: u64,
    pub out_of_order: u64,
    pub non_finite: u64,
    /// Silences longer than `max_gap_s` (each restarted the output clock).
    pub restarts: u64,
    pub emitted: u64,
}

/// Any-rate samples in, 60 Hz frames out (see the module doc for the policy).
#[derive(Debug, Clone)]
pub struct OnlineResampler {
    rate_hz: f64,
    /// A silence longer than this restarts the output clock [s].
    pub max_gap_s: f64,
    latest: Option<(f64, HmdFrame)>,
    /// Start of the current run of output times and the index of the next one.
    clock_start_s: f64,
    next_index: u64,
    ready: VecDeque<ResampledFrame>,
    stats: ResamplerStats,
}

impl Default for OnlineResampler {
    fn default() -> Self {
        Self::new(SESSION_RATE_HZ)
    }
}

fn lerp_pose(a: &Pose6, b: &Pose6, w: f32) -> Pose6 {
    Pose6 { rotation: a.rotation.slerp(b.rotation, w).normalize(), position_m: a.position_m.lerp(b.position_m, w) }
}

fn lerp_frame(a: &HmdFrame, b: &HmdFrame, w: f32) -> HmdFrame {
    let both = |x: Option<Pose6>, y: Option<Pose6>| match (x, y) {
        (Some(x), Some(y)) => Some(lerp_pose(&x, &y, w)),
        _ => None,
    };
    HmdFrame {
        head: lerp_pose(&a.head, &b.head, w),
        left_hand: both(a.left_hand, b.left_hand),
        right_hand: both(a.right_hand, b.right_hand),
    }
}

impl OnlineResampler {
    /// Output at `rate_hz` (60 for `Session`); `max_gap_s` defaults to [`DEFAULT_MAX_GAP_S`].
    pub fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            max_gap_s: DEFAULT_MAX_GAP_S,
            latest: None,
            clock_start_s: 0.0,
            next_index: 0,
            ready: VecDeque::new(),
            stats: ResamplerStats::default(),
        }
    }

    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    pub fn stats(&self) -> ResamplerStats {
        self.stats
    }

    /// Forget the stream (the next sample starts a new clock); counters are kept.
    pub fn reset(&mut self) {
        self.latest = None;
        self.ready.clear();
    }

    fn output_time_s(&self, index: u64) -> f64 {
        self.clock_start_s + index as f64 / self.rate_hz
    }

    fn emit(&mut self, time_s: f64, hmd: HmdFrame, restarted: bool) {
        self.ready.push_back(ResampledFrame { time_s, hmd, restarted });
        self.stats.emitted += 1;
    }

    fn restart_at(&mut self, time_s: f64, hmd: HmdFrame) {
        self.clock_start_s = time_s;
        self.next_index = 1;
        self.emit(time_s, hmd, true);
    }

    /// Feed one sample; returns how many 60 Hz frames became ready (take them with
    /// [`Self::pop`] or [`Self::drain`]).
    pub fn push(&mut self, time_s: f64, hmd: HmdFrame) -> Result<usize, Rejected> {
        if !time_s.is_finite() {
            self.stats.non_finite += 1;
            return Err(Rejected::NonFiniteTime { time_s });
        }
        let before = self.ready.len();
        match self.latest {
            None => self.restart_at(time_s, hmd),
            Some((latest_s, _)) if time_s <= latest_s => {
                self.stats.out_of_order += 1;
                return Err(Rejected::OutOfOrder { time_s, latest_s });
            }
            Some((latest_s, _)) if time_s - latest_s > self.max_gap_s => {
                self.stats.restarts += 1;
                self.restart_at(time_s, hmd);
            }
            Some((latest_s, latest)) => {
                // Every output time in (latest_s, time_s] now has both neighbours.
                loop {
                    let t = self.output_time_s(self.next_index);
                    if t > time_s + 1e-9 {
                        break;
                    }
                    // On a sample's own time the sample itself (its hands as seen), else the blend.
                    let out = if (time_s - t).abs() < 1e-9 {
                        hmd
                    } else {
                        lerp_frame(&latest, &hmd, (((t - latest_s) / (time_s - latest_s)).clamp(0.0, 1.0)) as f32)
                    };
                    self.emit(t, out, false);
                    self.next_index += 1;
                }
            }
        }
        self.latest = Some((time_s, hmd));
        self.stats.accepted += 1;
        Ok(self.ready.len() - before)
    }

    /// The oldest ready frame.
    pub fn pop(&mut self) -> Option<ResampledFrame> {
        self.ready.pop_front()
    }

    /// Every ready frame, oldest first.
    pub fn drain(&mut self) -> impl Iterator<Item = ResampledFrame> + '_ {
        self.ready.drain(..)
    }
}

#[cfg(test)]
mod tests {
    use glam::{Quat, Vec3};

    use super::*;
    use crate::log::TrackingLog;

    fn frame_at(time_s: f64, hands: bool) -> LogFrame {
        let t = time_s as f32;
        let head = Pose6 { rotation: Quat::from_rotation_y(0.7 * t), position_m: Vec3::new(0.3 * t, 1.6, -0.2 * t) };
        let hand = |side: f32| Pose6 {
            rotation: Quat::from_rotation_z(side * t),
            position_m: Vec3::new(side * 0.3, 1.0 + 0.1 * (3.0 * t).sin(), 0.2),
        };
        let tracked = hands && (time_s * 3.0).fract() < 0.6;
        LogFrame {
            time_s,
            hmd: HmdFrame { head, left_hand: tracked.then(|| hand(1.0)), right_hand: Some(hand(-1.0)) },
            ground_truth: None,
        }
    }

    fn log_of(frames: Vec<LogFrame>) -> TrackingLog {
        TrackingLog { header: LogHeader::new("test", None, None), frames }
    }

    fn assert_close(a: &HmdFrame, b: &HmdFrame) {
        assert!(a.head.position_m.distance(b.head.position_m) < 1e-5, "{a:?} vs {b:?}");
        assert!(a.head.rotation.dot(b.head.rotation).abs() > 1.0 - 1e-6);
        assert_eq!(a.left_hand.is_some(), b.left_hand.is_some());
        assert_eq!(a.right_hand.is_some(), b.right_hand.is_some());
        if let (Some(x), Some(y)) = (a.left_hand, b.left_hand) {
            assert!(x.position_m.distance(y.position_m) < 1e-5);
        }
    }

    /// The frame at `t` interpolated between the recorded neighbours, written out as the policy
    /// states it (what the offline `resample` computes too).
    fn reference_at(frames: &[LogFrame], t: f64) -> HmdFrame {
        if let Some(f) = frames.iter().find(|f| (f.time_s - t).abs() < 1e-9) {
            return f.hmd;
        }
        let i = frames.iter().rposition(|f| f.time_s <= t).unwrap_or(0).min(frames.len() - 2);
        let (a, b) = (&frames[i], &frames[i + 1]);
        lerp_frame(&a.hmd, &b.hmd, (((t - a.time_s) / (b.time_s - a.time_s)).clamp(0.0, 1.0)) as f32)
    }

    /// Irregular ~90 Hz input: every 60 Hz output time, interpolated as the policy says.
    #[test]
    fn irregular_input_comes_out_at_60_hz_interpolated() {
        let mut t = 0.0;
        let mut frames = Vec::new();
        for k in 0..400 {
            frames.push(frame_at(t, true));
            // 90 Hz with ±30 % jitter, deterministic.
            t += (1.0 / 90.0) * (1.0 + 0.3 * ((k as f64) * 1.7).sin());
        }
        let log = log_of(frames);
        let mut online = OnlineResampler::default();
        let mut out = Vec::new();
        for f in &log.frames {
            online.push(f.time_s, f.hmd).unwrap();
            out.extend(online.drain());
        }
        let span_s = log.duration_s();
        assert_eq!(out.len(), (span_s * 60.0 + 1e-9).floor() as usize + 1);
        for (k, o) in out.iter().enumerate() {
            assert!((o.time_s - k as f64 / 60.0).abs() < 1e-9);
            assert_close(&o.hmd, &reference_at(&log.frames, o.time_s));
        }
        // Hands come and go in the input; so they do in the output.
        assert!(out.iter().any(|o| o.hmd.left_hand.is_none()) && out.iter().any(|o| o.hmd.left_hand.is_some()));
        assert!(out[0].restarted && out[1..].iter().all(|f| !f.restarted));
        assert_eq!(online.stats().emitted as usize, out.len());
    }

    #[test]
    fn sixty_hz_input_comes_out_unchanged_with_no_delay() {
        let mut r = OnlineResampler::default();
        for k in 0..120 {
            let f = frame_at(k as f64 / 60.0, true);
            assert_eq!(r.push(f.time_s, f.hmd), Ok(1), "frame {k} must come out when it arrives");
            let out = r.pop().unwrap();
            assert_close(&out.hmd, &f.hmd);
        }
    }

    #[test]
    fn latency_is_at_most_one_input_interval_at_120_and_72_hz() {
        for rate in [120.0, 72.0] {
            let mut r = OnlineResampler::default();
            let mut emitted = 0u64;
            for k in 0..300 {
                let t = k as f64 / rate;
                r.push(t, frame_at(t, false).hmd).unwrap();
                for out in r.drain() {
                    emitted += 1;
                    assert!(out.time_s <= t + 1e-9 && t - out.time_s < 1.0 / rate + 1e-9, "{rate}: {out:?} at {t}");
                }
            }
            let span_s = 299.0 / rate;
            assert_eq!(emitted, (span_s * 60.0 + 1e-6).floor() as u64 + 1, "{rate} Hz");
        }
    }

    #[test]
    fn out_of_order_and_non_finite_samples_are_dropped_and_counted() {
        let mut r = OnlineResampler::default();
        let f = |t: f64| frame_at(t, true).hmd;
        r.push(0.0, f(0.0)).unwrap();
        r.push(0.02, f(0.02)).unwrap();
        assert_eq!(r.push(0.01, f(0.01)), Err(Rejected::OutOfOrder { time_s: 0.01, latest_s: 0.02 }));
        assert!(matches!(r.push(0.02, f(0.02)), Err(Rejected::OutOfOrder { .. })));
        assert!(matches!(r.push(f64::NAN, f(0.0)), Err(Rejected::NonFiniteTime { .. })));
        r.push(0.04, f(0.04)).unwrap();
        let s = r.stats();
        assert_eq!((s.accepted, s.out_of_order, s.non_finite), (3, 2, 1));
        let times: Vec<f64> = r.drain().map(|o| o.time_s).collect();
        assert_eq!(times.len(), 3);
        assert!((times[2] - 2.0 / 60.0).abs() < 1e-9);
    }

    #[test]
    fn a_long_silence_restarts_the_clock_instead_of_interpolating() {
        let mut r = OnlineResampler::default();
        r.push(0.0, frame_at(0.0, true).hmd).unwrap();
        r.push(1.0 / 60.0, frame_at(1.0 / 60.0, true).hmd).unwrap();
        let before = r.drain().count();
        assert_eq!(r.push(2.0, frame_at(2.0, true).hmd), Ok(1));
        let out = r.pop().unwrap();
        assert!(out.restarted && (out.time_s - 2.0).abs() < 1e-12);
        assert_eq!((before, r.stats().restarts), (2, 1));
        assert_eq!(r.push(2.0 + 1.0 / 60.0, frame_at(2.0, true).hmd), Ok(1));
    }

    #[test]
    fn hands_are_tracked_only_when_both_neighbours_saw_them() {
        let mut r = OnlineResampler::default();
        let mut a = frame_at(0.0, true).hmd;
        let mut b = frame_at(0.05, true).hmd;
        a.left_hand = Some(a.right_hand.unwrap_or(a.head));
        b.left_hand = None;
        r.push(0.0, a).unwrap();
        r.push(0.05, b).unwrap();
        let out: Vec<ResampledFrame> = r.drain().collect();
        assert!(out[0].hmd.left_hand.is_some());
        assert!(out[1..].iter().all(|o| o.hmd.left_hand.is_none() && o.hmd.right_hand.is_some()));
    }

    #[test]
    fn frame_lines_parse_like_the_file_reader_and_errors_name_the_origin() {
        let line = r#"{"t":0.5,"head":{"p":[0.0,1.6,0.0],"q":[0.0,1.0,0.0,0.0]},"left":null,"right":{"p":[-0.2,1.0,0.3],"q":[0.0,0.0,0.0,1.0]}}"#;
        let frame = parse_frame_line(&format!("{line}\n"), "udp packet 1").unwrap();
        assert_eq!(frame.time_s, 0.5);
        assert!(frame.hmd.left_hand.is_none() && frame.hmd.right_hand.is_some());
        // OpenXR's view looks along -Z; nemo's head along +Z: view · R_y(180°) is the identity here.
        assert!(frame.hmd.head.rotation.dot(Quat::IDENTITY).abs() > 0.9999);

        let bad = line.replace("[0.0,1.0,0.0,0.0]", "[0.0,2.0,0.0,0.0]");
        let e = parse_frame_line(&bad, "udp packet 2").unwrap_err().to_string();
        assert!(e.starts_with("udp packet 2:1: head.q: not a unit quaternion"), "{e}");
        for (text, want) in [
            ("", "empty frame line"),
            ("{\"t\":0.5", "udp packet 3:1:"),
            ("not json", "udp packet 3:1:"),
            (r#"{"format":"nemolog","version":1,"units":"m","frame":"openxr-stage","source":"x"}"#, "udp packet 3:1:"),
        ] {
            let e = parse_frame_line(text, "udp packet 3").unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
        let two = format!("{line}\n{line}\n");
        assert!(parse_frame_line(&two, "p").unwrap_err().to_string().contains("several lines"));
    }
}
