//! Reading `.nemolog` files. Every problem is an error naming the file, the line and the field.

use std::path::Path;

use glam::{DQuat, DVec3, Quat, Vec3};

use super::format::{FORMAT_NAME, FORMAT_VERSION, FrameRecord, GroundTruthRecord, LogHeader, PoseRecord};
use super::openxr::{Tracked, to_canonical};
use super::{LogFrame, TrackingLog};
use crate::headset::{HmdFrame, Pose6};
use crate::motion::Pose;
use crate::skeleton::JOINT_COUNT;

/// How far a quaternion's norm may be from 1. Within it the quaternion is renormalised: a
/// log written with 2–4 decimals (each component off by up to 5e-3) is still a good log, and
/// float32 round trips stay far inside it. Beyond it the quaternion is refused — it is then
/// not rounding but a wrong field (a zero, a scaled or a half-written quaternion).
pub const UNIT_TOLERANCE: f64 = 1e-2;

/// The largest file `read_log` reads (1 GiB, about 14 hours at 60 Hz with ground truth):
/// reading holds the text and the frames in memory, about three times the file's size.
pub const MAX_LOG_BYTES: u64 = 1 << 30;

/// Timestamps must lie in [0, MAX_TIME_S] s: a recorder counts from its start or from an
/// epoch (Unix time, 1.8e9 s today, fits; so does OpenXR's XrTime in seconds); a negative or
/// larger time is the trace of a sign, unit (ns written as s) or clock bug. At 1e10 s an f64
/// still resolves 2 µs, far below a frame.
pub const MAX_TIME_S: f64 = 1e10;

/// A log that could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{path}:{line}: {}{message}", field.as_deref().map(|f| format!("{f}: ")).unwrap_or_default())]
pub struct LogError {
    pub path: String,
    /// 1-based line; 0 for the file as a whole.
    pub line: usize,
    /// The field at fault (`head.q`, `t`, `gt.rotations[3]` …), when one is.
    pub field: Option<String>,
    pub message: String,
}

/// Read a `.nemolog` file as recorded (no resampling).
pub fn read_log(path: &Path) -> Result<TrackingLog, LogError> {
    let text = crate::read_bounded_text(path, MAX_LOG_BYTES).map_err(|e| LogError {
        path: path.display().to_string(),
        line: e.line,
        field: None,
        message: e.message,
    })?;
    parse_log(&text, &path.display().to_string())
}

/// Parse `.nemolog` text; `origin` names it in errors. A UTF-8 byte-order mark, CRLF line
/// ends and blank lines (trailing ones included) are what real writers produce, and accepted.
pub fn parse_log(text: &str, origin: &str) -> Result<TrackingLog, LogError> {
    // Windows tools (PowerShell's Out-File, Notepad) start UTF-8 text with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, field: Option<&str>, message: String| LogError {
        path: origin.to_string(),
        line,
        field: field.map(str::to_string),
        message,
    };
    let lines: Vec<(usize, &str)> =
        text.lines().enumerate().map(|(i, l)| (i + 1, l)).filter(|(_, l)| !l.trim().is_empty()).collect();
    let last_line_unterminated = !text.is_empty() && !text.ends_with('\n');
    let last_number = lines.last().map(|(n, _)| *n);
    let parse_error = |n: usize, e: String| {
        if last_line_unterminated && Some(n) == last_number {
            err(n, None, format!("truncated last line (no newline at the end, and not a complete record: {e})"))
        } else {
            err(n, None, e)
        }
    };

    let Some(&(header_line, header_text)) = lines.first() else {
        return Err(err(1, None, "empty file, expected a header line".into()));
    };
    let header: LogHeader = from_json(header_text).map_err(|(field, e)| match field {
        Some(f) => err(header_line, Some(&f), e),
        None => parse_error(header_line, format!("not a header line: {e}")),
    })?;
    check_header(&header).map_err(|(field, e)| err(header_line, Some(field), e))?;

    let mut frames = Vec::with_capacity(lines.len().saturating_sub(1));
    let mut previous_t: Option<f64> = None;
    for &(n, line) in &lines[1..] {
        let record: FrameRecord = from_json(line).map_err(|(field, e)| match field {
            Some(f) => err(n, Some(&f), e),
            None => parse_error(n, e),
        })?;
        if let Some(prev) = previous_t
            && record.t <= prev
        {
            return Err(err(
                n,
                Some("t"),
                format!("time goes backwards or stands still: {} s after {} s", record.t, prev),
            ));
        }
        previous_t = Some(record.t);
        frames.push(frame(&record).map_err(|(field, e)| err(n, Some(&field), e))?);
    }
    if frames.is_empty() {
        return Err(err(header_line, None, "the log has a header but no frames".into()));
    }
    Ok(TrackingLog { header, frames })
}

/// Deserialise one line, naming the field at fault when serde can.
fn from_json<T: serde::de::DeserializeOwned>(line: &str) -> Result<T, (Option<String>, String)> {
    let hint = |e: &serde_json::Error| {
        if e.is_syntax() && (line.contains("NaN") || line.contains("Infinity")) {
            " (NaN and infinities are not numbers in JSON, nor valid poses)"
        } else {
            ""
        }
    };
    let mut de = serde_json::Deserializer::from_str(line);
    let value = serde_path_to_error::deserialize::<_, T>(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let message = format!("{inner}{}", hint(&inner));
        if path == "." || inner.is_syntax() || inner.is_eof() { (None, message) } else { (Some(path), message) }
    })?;
    de.end().map_err(|e| (None, format!("{e}{}", hint(&e))))?;
    Ok(value)
}

fn check_header(h: &LogHeader) -> Result<(), (&'static str, String)> {
    if h.format != FORMAT_NAME {
        return Err(("format", format!("expected \"{FORMAT_NAME}\", found \"{}\"", h.format)));
    }
    if h.version != FORMAT_VERSION {
        return Err((
            "version",
            format!("this reader knows version {FORMAT_VERSION}, the file is version {}", h.version),
        ));
    }
    if h.units != "m" {
        return Err(("units", format!("expected \"m\", found \"{}\"", h.units)));
    }
    if h.frame != "openxr-stage" {
        return Err(("frame", format!("expected \"openxr-stage\", found \"{}\"", h.frame)));
    }
    if let Some(fps) = h.fps
        && !(fps > 0.0 && fps.is_finite())
    {
        return Err(("fps", format!("must be a positive rate, found {fps}")));
    }
    if let Some(s) = &h.scenario
        && s != "mc"
        && s != "ht"
    {
        return Err(("scenario", format!("expected \"mc\" or \"ht\", found \"{s}\"")));
    }
    Ok(())
}

fn unit_quat(q: [f64; 4], field: &str) -> Result<Quat, (String, String)> {
    let d = DQuat::from_xyzw(q[0], q[1], q[2], q[3]);
    let norm = d.length();
    if !norm.is_finite() || (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err((
            field.to_string(),
            format!(
                "not a unit quaternion (norm {norm:.6}); expected [x, y, z, w] with norm within {UNIT_TOLERANCE} of 1"
            ),
        ));
    }
    Ok(d.normalize().as_quat())
}

fn position(p: [f64; 3], field: &str) -> Result<Vec3, (String, String)> {
    let v = DVec3::from_array(p);
    if !v.is_finite() || v.abs().max_element() > 1e4 {
        return Err((field.to_string(), format!("position {p:?} is not a finite stage position in metres")));
    }
    Ok(v.as_vec3())
}

fn pose(r: &PoseRecord, which: Tracked, name: &str) -> Result<Pose6, (String, String)> {
    Ok(Pose6 {
        rotation: to_canonical(which, unit_quat(r.q, &format!("{name}.q"))?),
        position_m: position(r.p, &format!("{name}.p"))?,
    })
}

fn ground_truth(g: &GroundTruthRecord) -> Result<Pose, (String, String)> {
    if g.rotations.len() != JOINT_COUNT {
        return Err((
            "gt.rotations".into(),
            format!("expected {JOINT_COUNT} NeMo-22 local rotations, found {}", g.rotations.len()),
        ));
    }
    let mut local_rotations = [Quat::IDENTITY; JOINT_COUNT];
    for (j, q) in g.rotations.iter().enumerate() {
        local_rotations[j] = unit_quat(*q, &format!("gt.rotations[{j}]"))?;
    }
    Ok(Pose { local_rotations, root_m: position(g.root, "gt.root")? })
}

fn frame(r: &FrameRecord) -> Result<LogFrame, (String, String)> {
    if !r.t.is_finite() {
        return Err(("t".into(), format!("time {} is not finite", r.t)));
    }
    if !(0.0..=MAX_TIME_S).contains(&r.t) {
        return Err(("t".into(), format!("time {} s is outside [0, {MAX_TIME_S:e}] s", r.t)));
    }
    let hmd = HmdFrame {
        head: pose(&r.head, Tracked::Head, "head")?,
        left_hand: r.left.as_ref().map(|p| pose(p, Tracked::LeftWrist, "left")).transpose()?,
        right_hand: r.right.as_ref().map(|p| pose(p, Tracked::RightWrist, "right")).transpose()?,
    };
    Ok(LogFrame { time_s: r.t, hmd, ground_truth: r.gt.as_ref().map(ground_truth).transpose()? })
}
