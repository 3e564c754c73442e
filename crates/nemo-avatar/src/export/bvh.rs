//! NeMo-22 motion as BVH: the hierarchy with the user's (scaled) bone offsets, the root's
//! position and every joint's rotation as Z, X, Y Euler channels, in centimetres, written frame
//! by frame (the frame count is known up front, so nothing is held back).
//!
//! BVH has no field for units, and a comment line is not part of the format (readers differ on
//! it), so the unit is stated where a reader of the file can find it without breaking one:
//! centimetres, always ([`BVH_UNITS_PER_M`]; `nemo run` prints it, `docs/export.md` says so) —
//! what MotionBuilder and the CMU and Bandai Namco files use. Y is up and the body faces −Z at
//! rest, as NeMo-22 does. The root's OFFSET is zero and its position channels carry the
//! pelvis's world position: readers that add the OFFSET to the channels (MotionBuilder) and
//! readers that take the channels as absolute (Blender, nemo) then agree.

use glam::{EulerRot, Quat, Vec3};
use nemo_core::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS, Skeleton};

use super::{ExportError, PartialFile};

/// Centimetres per metre: the BVH's unit.
pub const BVH_UNITS_PER_M: f32 = 100.0;

/// End Site offsets of NeMo-22's leaves (head, feet, wrists) [m]: where the bone a reader
/// draws to the leaf ends (the head's top, the toes, the hand's middle).
fn end_site_m(j: usize) -> Option<Vec3> {
    use nemo_core::skeleton::joint;
    match j {
        joint::HEAD => Some(Vec3::new(0.0, 0.12, 0.0)),
        joint::LEFT_FOOT | joint::RIGHT_FOOT => Some(Vec3::new(0.0, 0.0, 0.08)),
        joint::LEFT_WRIST => Some(Vec3::new(0.08, 0.0, 0.0)),
        joint::RIGHT_WRIST => Some(Vec3::new(-0.08, 0.0, 0.0)),
        _ => None,
    }
}

/// A BVH being written: [`BvhWriter::frame`] once per frame, then [`BvhWriter::finish`].
#[derive(Debug)]
pub struct BvhWriter {
    file: PartialFile,
    expected: usize,
    written: usize,
}

impl BvhWriter {
    /// The header for `frames` frames at `fps` on `skeleton` (the user's scaled NeMo-22).
    pub fn create(out: &std::path::Path, skeleton: &Skeleton, frames: usize, fps: f64) -> Result<Self, ExportError> {
        if frames == 0 {
            return Err(ExportError::NoFrames { path: out.to_path_buf() });
        }
        let mut file = PartialFile::create(out)?;
        let mut text = String::from("HIERARCHY\n");
        write_joint(&mut text, skeleton, 0, 0);
        text += &format!("MOTION\nFrames: {frames}\nFrame Time: {:.9}\n", 1.0 / fps);
        file.write_all(text.as_bytes())?;
        Ok(Self { file, expected: frames, written: 0 })
    }

    /// One frame: NeMo-22 local rotations and the root (pelvis) position [m].
    pub fn frame(&mut self, local_rotations: &[Quat; JOINT_COUNT], root_m: Vec3) -> Result<(), ExportError> {
        let mut line = String::with_capacity(16 * (3 + 3 * JOINT_COUNT));
        let p = root_m * BVH_UNITS_PER_M;
        line += &format!("{:.4} {:.4} {:.4}", p.x, p.y, p.z);
        for j in depth_first() {
            let (z, x, y) = local_rotations[j].normalize().to_euler(EulerRot::ZXY);
            line += &format!(" {:.6} {:.6} {:.6}", z.to_degrees(), x.to_degrees(), y.to_degrees());
        }
        line.push('\n');
        self.file.write_all(line.as_bytes())?;
        self.written += 1;
        Ok(())
    }

    pub fn target(&self) -> &std::path::Path {
        self.file.target()
    }

    /// Check the count and move the file to its name.
    pub fn finish(self) -> Result<usize, ExportError> {
        if self.written != self.expected {
            return Err(ExportError::FrameCount {
                path: self.file.target().to_path_buf(),
                expected: self.expected,
                written: self.written,
            });
        }
        self.file.commit()?;
        Ok(self.written)
    }
}

/// NeMo-22's joints in the order the hierarchy lists them (depth first, children in index
/// order): the order of each frame's channels.
fn depth_first() -> Vec<usize> {
    fn visit(j: usize, out: &mut Vec<usize>) {
        out.push(j);
        for c in (0..JOINT_COUNT).filter(|&c| PARENTS[c] == Some(j)) {
            visit(c, out);
        }
    }
    let mut out = Vec::with_capacity(JOINT_COUNT);
    visit(0, &mut out);
    out
}

fn write_joint(text: &mut String, skeleton: &Skeleton, j: usize, depth: usize) {
    let pad = "  ".repeat(depth);
    let o = if PARENTS[j].is_none() { Vec3::ZERO } else { skeleton.offsets_m[j] * BVH_UNITS_PER_M };
    if PARENTS[j].is_none() {
        *text += &format!("ROOT {}\n{pad}{{\n", JOINT_NAMES[j]);
        *text += &format!("{pad}  OFFSET {:.6} {:.6} {:.6}\n", o.x, o.y, o.z);
        *text += &format!("{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    } else {
        *text += &format!("{pad}JOINT {}\n{pad}{{\n", JOINT_NAMES[j]);
        *text += &format!("{pad}  OFFSET {:.6} {:.6} {:.6}\n", o.x, o.y, o.z);
        *text += &format!("{pad}  CHANNELS 3 Zrotation Xrotation Yrotation\n");
    }
    let children: Vec<usize> = (0..JOINT_COUNT).filter(|&c| PARENTS[c] == Some(j)).collect();
    if children.is_empty() {
        let e = end_site_m(j).unwrap_or(Vec3::new(0.0, 0.05, 0.0)) * BVH_UNITS_PER_M;
        *text += &format!("{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {:.6} {:.6} {:.6}\n{pad}  }}\n", e.x, e.y, e.z);
    }
    for c in children {
        write_joint(text, skeleton, c, depth + 1);
    }
    *text += &format!("{pad}}}\n");
}
