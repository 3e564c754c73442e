//! The BVH reader. Every malformed case is an error that names the file, the line and what
//! was expected there; nothing panics on input.

use std::path::Path;

use glam::Vec3;

use super::{Bvh, BvhJoint, Channel};

/// A BVH file that could not be read: where, and what was wrong.
#[derive(Debug, thiserror::Error)]
#[error("{path}:{line}: {message}")]
pub struct BvhError {
    pub path: String,
    /// 1-based line number; 0 when the problem is the file as a whole (e.g. unreadable).
    pub line: usize,
    pub message: String,
}

/// The largest BVH file `read_bvh` reads (512 MiB: hours of a 70-joint rig at 120 Hz).
/// Parsing holds the text and its tokens, about four times the file's size.
pub const MAX_BVH_BYTES: u64 = 512 << 20;

/// The deepest joint nesting accepted (the parser recurses per level). Real rigs are under
/// 20 deep (hips → spine ×3 → neck → head; hips → shoulder → arm → hand → finger ×3).
pub const MAX_BVH_DEPTH: usize = 64;

/// The most joints accepted: full-body rigs with fingers and face have a few hundred.
pub const MAX_BVH_JOINTS: usize = 2048;

/// The frame time must lie in this range [s]: 10 kHz to 1 Hz. Motion is resampled to 60 Hz
/// after reading, so the frame time bounds how many frames one recorded frame becomes.
pub const BVH_FRAME_TIME_RANGE_S: (f32, f32) = (1e-4, 1.0);

/// The longest motion accepted [s] (frames × frame time): 24 hours. Resampled to 60 Hz it is
/// 5.2 M poses; a header declaring more is refused before anything is allocated for it.
pub const MAX_BVH_DURATION_S: f64 = 86_400.0;

/// Read and parse a BVH file.
pub fn read_bvh(path: &Path) -> Result<Bvh, BvhError> {
    let text = crate::read_bounded_text(path, MAX_BVH_BYTES).map_err(|e| BvhError {
        path: path.display().to_string(),
        line: e.line,
        message: e.message,
    })?;
    parse_bvh(&text, &path.display().to_string())
}

/// Parse BVH text; `origin` names it in errors (a path, or e.g. `<memory>`). A UTF-8
/// byte-order mark, CRLF line ends, tabs and blank lines are accepted (Windows exporters
/// write them).
pub fn parse_bvh(text: &str, origin: &str) -> Result<Bvh, BvhError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut p = Parser { origin, tokens: tokenize(text), pos: 0, last_line: text.lines().count().max(1) };
    p.parse()
}

#[derive(Clone, Copy)]
struct Token<'a> {
    text: &'a str,
    line: usize,
}

fn tokenize(text: &str) -> Vec<Token<'_>> {
    text.lines()
        .enumerate()
        .flat_map(|(i, l)| l.split_whitespace().map(move |t| Token { text: t, line: i + 1 }))
        .collect()
}

struct Parser<'a> {
    origin: &'a str,
    tokens: Vec<Token<'a>>,
    pos: usize,
    last_line: usize,
}

impl<'a> Parser<'a> {
    fn error(&self, line: usize, message: impl Into<String>) -> BvhError {
        BvhError { path: self.origin.to_string(), line, message: message.into() }
    }

    /// The line of the next token, or the file's last line at end of input.
    fn line(&self) -> usize {
        self.tokens.get(self.pos).map_or(self.last_line, |t| t.line)
    }

    fn next(&mut self, expected: &str) -> Result<Token<'a>, BvhError> {
        let Some(t) = self.tokens.get(self.pos).copied() else {
            return Err(self.error(self.last_line, format!("unexpected end of file, expected {expected}")));
        };
        self.pos += 1;
        Ok(t)
    }

    fn expect(&mut self, keyword: &str) -> Result<usize, BvhError> {
        let t = self.next(&format!("'{keyword}'"))?;
        if t.text.eq_ignore_ascii_case(keyword) {
            Ok(t.line)
        } else {
            Err(self.error(t.line, format!("expected '{keyword}', found '{}'", t.text)))
        }
    }

    fn number(&mut self, what: &str) -> Result<f32, BvhError> {
        let t = self.next(what)?;
        let v: f32 = t
            .text
            .parse()
            .map_err(|_| self.error(t.line, format!("expected a number for {what}, found '{}'", t.text)))?;
        if !v.is_finite() {
            return Err(self.error(t.line, format!("{what} is not finite ('{}')", t.text)));
        }
        Ok(v)
    }

    fn vec3(&mut self, what: &str) -> Result<Vec3, BvhError> {
        Ok(Vec3::new(
            self.number(&format!("{what} x"))?,
            self.number(&format!("{what} y"))?,
            self.number(&format!("{what} z"))?,
        ))
    }

    fn parse(&mut self) -> Result<Bvh, BvhError> {
        if self.tokens.is_empty() {
            return Err(self.error(1, "empty file, expected 'HIERARCHY'"));
        }
        self.expect("HIERARCHY")?;
        let kw = self.next("'ROOT'")?;
        if !kw.text.eq_ignore_ascii_case("ROOT") {
            return Err(self.error(kw.line, format!("expected 'ROOT', found '{}'", kw.text)));
        }
        let mut joints = Vec::new();
        let mut channel_count = 0;
        self.joint(None, 0, &mut joints, &mut channel_count)?;
        if let Some(t) = self.tokens.get(self.pos)
            && !t.text.eq_ignore_ascii_case("MOTION")
        {
            return Err(self.error(
                t.line,
                format!("expected 'MOTION' after the hierarchy (only one ROOT is supported), found '{}'", t.text),
            ));
        }
        self.expect("MOTION")?;
        self.expect("Frames:")?;
        let frames_line = self.line();
        let frames_token = self.next("the frame count")?;
        let frames: usize = frames_token.text.parse().map_err(|_| {
            self.error(frames_line, format!("expected a whole number of frames, found '{}'", frames_token.text))
        })?;
        let line = self.expect("Frame")?;
        let time_token = self.next("'Time:'")?;
        if !time_token.text.eq_ignore_ascii_case("Time:") {
            return Err(self.error(line, format!("expected 'Frame Time:', found 'Frame {}'", time_token.text)));
        }
        let time_line = self.line();
        let frame_time_s = self.number("the frame time")?;
        if frame_time_s <= 0.0 {
            return Err(self.error(time_line, format!("frame time must be positive, found {frame_time_s}")));
        }
        let (shortest, longest) = BVH_FRAME_TIME_RANGE_S;
        if !(shortest..=longest).contains(&frame_time_s) {
            return Err(self.error(
                time_line,
                format!("frame time {frame_time_s} s is outside [{shortest}, {longest}] s (10 kHz to 1 Hz)"),
            ));
        }
        let duration_s = frames as f64 * f64::from(frame_time_s);
        if duration_s > MAX_BVH_DURATION_S {
            return Err(self.error(
                frames_line,
                format!(
                    "the header declares {frames} frames of {frame_time_s} s ({:.0} hours), more than the {} hours \
                     this reader accepts",
                    duration_s / 3600.0,
                    MAX_BVH_DURATION_S / 3600.0
                ),
            ));
        }
        let values = self.frames(frames, channel_count, &joints)?;
        Ok(Bvh { joints, frame_time_s, channel_count, values })
    }

    fn joint(
        &mut self,
        parent: Option<usize>,
        depth: usize,
        joints: &mut Vec<BvhJoint>,
        channel_count: &mut usize,
    ) -> Result<(), BvhError> {
        let name_line = self.line();
        if depth >= MAX_BVH_DEPTH {
            return Err(self.error(name_line, format!("joints nested more than {MAX_BVH_DEPTH} deep")));
        }
        if joints.len() >= MAX_BVH_JOINTS {
            return Err(self.error(name_line, format!("more than {MAX_BVH_JOINTS} joints")));
        }
        let name = self.next("a joint name")?.text;
        if name == "{" {
            return Err(self.error(name_line, "expected a joint name before '{'"));
        }
        self.expect("{")?;
        self.expect("OFFSET")?;
        let offset = self.vec3(&format!("OFFSET of joint '{name}'"))?;
        self.expect("CHANNELS")?;
        let count_line = self.line();
        let count_token = self.next("the channel count")?;
        let count: usize = count_token.text.parse().ok().filter(|c| *c <= 6).ok_or_else(|| {
            self.error(
                count_line,
                format!("expected a channel count from 0 to 6 for joint '{name}', found '{}'", count_token.text),
            )
        })?;
        let mut channels = Vec::with_capacity(count);
        for _ in 0..count {
            let t = self.next("a channel name")?;
            let c = Channel::from_name(t.text).ok_or_else(|| {
                self.error(
                    t.line,
                    format!("expected a channel name (Xposition … Zrotation) for joint '{name}', found '{}'", t.text),
                )
            })?;
            if channels.contains(&c) {
                return Err(self.error(t.line, format!("channel '{}' repeated in joint '{name}'", t.text)));
            }
            channels.push(c);
        }
        let index = joints.len();
        joints.push(BvhJoint {
            name: name.to_string(),
            parent,
            offset,
            channels,
            first_channel: *channel_count,
            end_site: None,
        });
        *channel_count += count;
        loop {
            let t = self.next("'JOINT', 'End Site' or '}'")?;
            match t.text {
                "}" => return Ok(()),
                s if s.eq_ignore_ascii_case("JOINT") => self.joint(Some(index), depth + 1, joints, channel_count)?,
                s if s.eq_ignore_ascii_case("End") => {
                    let site = self.next("'Site'")?;
                    if !site.text.eq_ignore_ascii_case("Site") {
                        return Err(self.error(site.line, format!("expected 'End Site', found 'End {}'", site.text)));
                    }
                    self.expect("{")?;
                    self.expect("OFFSET")?;
                    let end = self.vec3(&format!("End Site OFFSET of joint '{name}'"))?;
                    self.expect("}")?;
                    if joints[index].end_site.replace(end).is_some() {
                        return Err(self.error(site.line, format!("joint '{name}' has more than one End Site")));
                    }
                }
                other => {
                    return Err(self.error(
                        t.line,
                        format!("expected 'JOINT', 'End Site' or '}}' in joint '{name}', found '{other}'"),
                    ));
                }
            }
        }
    }

    fn frames(&mut self, frames: usize, channel_count: usize, joints: &[BvhJoint]) -> Result<Vec<f32>, BvhError> {
        // Never trust the header's count for the allocation: the values still to come bound it.
        let remaining = self.tokens.len().saturating_sub(self.pos);
        let mut values = Vec::with_capacity(frames.saturating_mul(channel_count).min(remaining));
        let channel_label = |k: usize| -> String {
            joints.iter().find(|j| k >= j.first_channel && k < j.first_channel + j.channels.len()).map_or_else(
                || format!("channel {k}"),
                |j| format!("{:?} of joint '{}'", j.channels[k - j.first_channel], j.name),
            )
        };
        for f in 0..frames {
            let Some(first) = self.tokens.get(self.pos) else {
                return Err(self.error(
                    self.last_line,
                    format!("truncated motion: the header declares {frames} frames, found {f}"),
                ));
            };
            let line = first.line;
            let start = self.pos;
            while self.tokens.get(self.pos).is_some_and(|t| t.line == line) {
                self.pos += 1;
            }
            let found = self.pos - start;
            if found != channel_count {
                return Err(self
                    .error(line, format!("frame {f} has {found} values, expected {channel_count} (one per channel)")));
            }
            for (k, t) in self.tokens[start..self.pos].iter().enumerate() {
                let v: f32 = t.text.parse().map_err(|_| {
                    self.error(
                        line,
                        format!("frame {f}: expected a number for {}, found '{}'", channel_label(k), t.text),
                    )
                })?;
                if !v.is_finite() {
                    return Err(
                        self.error(line, format!("frame {f}: {} is not finite ('{}')", channel_label(k), t.text))
                    );
                }
                values.push(v);
            }
        }
        if let Some(t) = self.tokens.get(self.pos) {
            return Err(self.error(t.line, format!("more motion lines than the {frames} frames the header declares")));
        }
        Ok(values)
    }
}
