//! Overlay geometry built on the CPU each frame: thick lines as camera-facing quads, markers as
//! small octahedra — so stick figures read at any resolution, also on a software rasteriser
//! whose lines are one pixel wide.

use glam::{Vec3, Vec4};
use nemo_core::skeleton::{JOINT_COUNT, PARENTS};

/// One overlay vertex: position [m] (12 bytes) and linear RGBA (16 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverlayVertex {
    pub position_m: Vec3,
    pub color: Vec4,
}

impl OverlayVertex {
    pub const BYTES: u64 = 28;
}

/// Triangles to draw on top of the scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overlay {
    pub vertices: Vec<OverlayVertex>,
    /// Where the camera is, to face the line quads towards it.
    pub eye_m: Vec3,
}

impl Overlay {
    pub fn new(eye_m: Vec3) -> Self {
        Self { vertices: Vec::new(), eye_m }
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.vertices.len() * OverlayVertex::BYTES as usize);
        for v in &self.vertices {
            for f in v.position_m.to_array().iter().chain(&v.color.to_array()) {
                out.extend_from_slice(&f.to_le_bytes());
            }
        }
        out
    }

    fn triangle(&mut self, a: Vec3, b: Vec3, c: Vec3, color: Vec4) {
        for p in [a, b, c] {
            self.vertices.push(OverlayVertex { position_m: p, color });
        }
    }

    /// A segment `width_m` wide, facing the camera.
    pub fn line(&mut self, a: Vec3, b: Vec3, width_m: f32, color: Vec4) {
        let along = b - a;
        let to_eye = self.eye_m - 0.5 * (a + b);
        let Some(side) = along.cross(to_eye).try_normalize() else { return };
        let s = side * (0.5 * width_m);
        self.triangle(a - s, a + s, b + s, color);
        self.triangle(a - s, b + s, b - s, color);
    }

    /// A small octahedron of radius `r_m`.
    pub fn marker(&mut self, p: Vec3, r_m: f32, color: Vec4) {
        let axes = [Vec3::X, Vec3::Y, Vec3::Z].map(|a| a * r_m);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    self.triangle(p + axes[0] * sx, p + axes[1] * sy, p + axes[2] * sz, color);
                }
            }
        }
    }

    /// NeMo-22 as bones and joints.
    pub fn stick_figure(&mut self, joints_m: &[Vec3; JOINT_COUNT], width_m: f32, color: Vec4) {
        for (j, parent) in PARENTS.iter().enumerate() {
            if let Some(p) = parent {
                self.line(joints_m[*p], joints_m[j], width_m, color);
            }
        }
        for p in joints_m {
            self.marker(*p, width_m * 0.9, color);
        }
    }

    /// A coordinate frame: the hand target's axes (x red, y green, z blue) and a marker.
    pub fn frame_axes(&mut self, position_m: Vec3, rotation: glam::Quat, size_m: f32, alpha: f32) {
        let colors =
            [Vec4::new(0.9, 0.2, 0.2, alpha), Vec4::new(0.2, 0.9, 0.2, alpha), Vec4::new(0.3, 0.4, 1.0, alpha)];
        for (axis, color) in [Vec3::X, Vec3::Y, Vec3::Z].into_iter().zip(colors) {
            self.line(position_m, position_m + rotation * axis * size_m, size_m * 0.15, color);
        }
    }
}
