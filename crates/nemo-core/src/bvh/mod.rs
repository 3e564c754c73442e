//! BVH motion files: the hierarchy, the channels and the frames, read with errors that name
//! the file, the line and what was expected.
//!
//! Semantics (those of the files in `../shared/data`, and of most exporters):
//! - A joint's local rotation is the product of its rotation channels in the order listed,
//!   `R = R_c1 · R_c2 · R_c3` acting on column vectors (so `Zrotation Xrotation Yrotation`
//!   is `Rz · Rx · Ry`), angles in degrees.
//! - A joint with position channels takes them as its local translation, replacing OFFSET
//!   on each axis it carries (axes it lacks keep the OFFSET value). Bandai Namco's rig needs
//!   exactly this: its Hips OFFSET is a leftover (−427 cm in Z) while the channels hold the
//!   real position, and every other joint's channels repeat its OFFSET.

mod parse;

use glam::{Quat, Vec3};

pub use parse::{
    BVH_FRAME_TIME_RANGE_S, BvhError, MAX_BVH_BYTES, MAX_BVH_DEPTH, MAX_BVH_DURATION_S, MAX_BVH_JOINTS, parse_bvh,
    read_bvh,
};

/// One channel of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "xposition" => Self::Xposition,
            "yposition" => Self::Yposition,
            "zposition" => Self::Zposition,
            "xrotation" => Self::Xrotation,
            "yrotation" => Self::Yrotation,
            "zrotation" => Self::Zrotation,
            _ => return None,
        })
    }
}

/// A joint of the hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    pub name: String,
    pub parent: Option<usize>,
    /// OFFSET from the parent, in the file's units.
    pub offset: Vec3,
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel within a frame's values.
    pub first_channel: usize,
    /// OFFSET of the End Site, when the joint has one.
    pub end_site: Option<Vec3>,
}

/// A parsed BVH file.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// Joints in file order: parents before children.
    pub joints: Vec<BvhJoint>,
    pub frame_time_s: f32,
    pub channel_count: usize,
    /// Frame-major channel values: frame f's values are `values[f * channel_count..][..channel_count]`.
    pub values: Vec<f32>,
}

/// One joint's transform in the file's world frame and units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhWorld {
    pub rotation: Quat,
    pub position: Vec3,
}

impl Bvh {
    pub fn frame_count(&self) -> usize {
        if self.channel_count == 0 { 0 } else { self.values.len() / self.channel_count }
    }

    pub fn fps(&self) -> f32 {
        1.0 / self.frame_time_s
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Local rotation and translation of `joint` at `frame`. An out-of-range frame reads as
    /// the zero pose (all channels 0), which is also what the rest pose means here.
    pub fn local(&self, joint: usize, frame: Option<usize>) -> (Quat, Vec3) {
        let j = &self.joints[joint];
        let values = frame
            .and_then(|f| self.values.get(f * self.channel_count + j.first_channel..))
            .map(|v| &v[..j.channels.len().min(v.len())]);
        let mut rotation = Quat::IDENTITY;
        let mut translation = j.offset;
        for (k, channel) in j.channels.iter().enumerate() {
            let v = values.and_then(|v| v.get(k).copied()).unwrap_or(0.0);
            match channel {
                Channel::Xposition if values.is_some() => translation.x = v,
                Channel::Yposition if values.is_some() => translation.y = v,
                Channel::Zposition if values.is_some() => translation.z = v,
                Channel::Xrotation => rotation *= Quat::from_rotation_x(v.to_radians()),
                Channel::Yrotation => rotation *= Quat::from_rotation_y(v.to_radians()),
                Channel::Zrotation => rotation *= Quat::from_rotation_z(v.to_radians()),
                _ => {}
            }
        }
        (rotation.normalize(), translation)
    }

    /// World transforms of every joint at `frame` (`None`: the zero pose, OFFSETs only).
    pub fn world(&self, frame: Option<usize>) -> Vec<BvhWorld> {
        let mut out: Vec<BvhWorld> = Vec::with_capacity(self.joints.len());
        for (i, j) in self.joints.iter().enumerate() {
            let (rotation, translation) = self.local(i, frame);
            let (rotation, translation) =
                if frame.is_none() { (Quat::IDENTITY, j.offset) } else { (rotation, translation) };
            out.push(match j.parent {
                None => BvhWorld { rotation, position: translation },
                Some(p) => {
                    let parent = out[p];
                    BvhWorld {
                        rotation: parent.rotation * rotation,
                        position: parent.position + parent.rotation * translation,
                    }
                }
            });
        }
        out
    }
}

#[cfg(test)]
mod tests;
