//! An orbit camera: yaw and pitch about a target, a distance, optional following of the avatar.

use glam::{Mat4, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at [m].
    pub target_m: Vec3,
    /// About +Y from +Z (0: looking at the avatar's front when it faces +Z) [rad].
    pub yaw_rad: f32,
    /// Above the horizon [rad].
    pub pitch_rad: f32,
    pub distance_m: f32,
    pub fov_y_deg: f32,
    /// Keep the target on the avatar's pelvis (height fixed).
    pub follow: bool,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target_m: Vec3::new(0.0, 1.0, 0.0),
            yaw_rad: 0.5,
            pitch_rad: 0.18,
            distance_m: 3.6,
            fov_y_deg: 40.0,
            follow: true,
        }
    }
}

impl OrbitCamera {
    pub fn eye_m(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        self.target_m + self.distance_m * Vec3::new(sy * cp, sp, cy * cp)
    }

    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        perspective_rh_zero_to_one(self.fov_y_deg.to_radians(), aspect.max(1e-3), 0.05, 100.0)
            * view_from_world_rh(self.eye_m(), self.target_m, Vec3::Y)
    }

    /// Follow a pelvis position: the target slides to it horizontally, at chest height.
    pub fn follow_pelvis(&mut self, pelvis_m: Vec3) {
        if self.follow {
            self.target_m = Vec3::new(pelvis_m.x, 1.0, pelvis_m.z);
        }
    }

    /// Mouse drag in points: orbit.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw_rad -= dx * 0.008;
        self.pitch_rad = (self.pitch_rad + dy * 0.008).clamp(-1.2, 1.45);
    }

    /// Pan in the view plane (turns following off).
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let forward = (self.target_m - self.eye_m()).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        let k = self.distance_m * 0.0015;
        self.target_m += (-dx * right + dy * up) * k;
        self.follow = false;
    }

    /// Scroll: zoom by a factor per notch.
    pub fn zoom(&mut self, scroll: f32) {
        self.distance_m = (self.distance_m * (-scroll * 0.002).exp()).clamp(0.5, 30.0);
    }
}

/// Right-handed perspective with wgpu's depth range [0, 1] (near → 0). Written out: glam 0.34
/// moved its camera constructors into version-specific modules.
pub fn perspective_rh_zero_to_one(fov_y_rad: f32, aspect: f32, near_m: f32, far_m: f32) -> Mat4 {
    let f = 1.0 / (0.5 * fov_y_rad).tan();
    let depth = far_m / (near_m - far_m);
    Mat4::from_cols(
        glam::Vec4::new(f / aspect, 0.0, 0.0, 0.0),
        glam::Vec4::new(0.0, f, 0.0, 0.0),
        glam::Vec4::new(0.0, 0.0, depth, -1.0),
        glam::Vec4::new(0.0, 0.0, near_m * depth, 0.0),
    )
}

/// `view_from_world` looking from `eye_m` at `target_m` (right-handed: the view looks along −Z).
pub fn view_from_world_rh(eye_m: Vec3, target_m: Vec3, up: Vec3) -> Mat4 {
    let f = (target_m - eye_m).normalize_or_zero();
    let s = f.cross(up).normalize_or_zero();
    let u = s.cross(f);
    Mat4::from_cols(
        glam::Vec4::new(s.x, u.x, -f.x, 0.0),
        glam::Vec4::new(s.y, u.y, -f.y, 0.0),
        glam::Vec4::new(s.z, u.z, -f.z, 0.0),
        glam::Vec4::new(-s.dot(eye_m), -u.dot(eye_m), f.dot(eye_m), 1.0),
    )
}
