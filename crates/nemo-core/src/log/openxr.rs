//! OpenXR's pose conventions ↔ nemo's canonical frames.
//!
//! Stage space and nemo's world share axes (right-handed, +Y up, metres), so positions map as
//! they are. Local frames differ:
//! - OpenXR's view pose looks along −Z with +X to the right; nemo's head frame looks along +Z
//!   with +X to the wearer's left: `head = view · R_y(180°)`.
//! - OpenXR's hand joints (`XR_EXT_hand_tracking`) point −Z toward the fingertips with +Y out
//!   of the back of the hand; nemo's wrists at rest (T-pose, palms down) point +X (left hand) or
//!   −X (right hand) toward the fingertips with +Y out of the back of the hand:
//!   `left_wrist = xr_wrist · R_y(+90°)`, `right_wrist = xr_wrist · R_y(−90°)`.

use std::f32::consts::{FRAC_PI_2, PI};

use glam::Quat;

/// Which tracked thing a pose belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tracked {
    Head,
    LeftWrist,
    RightWrist,
}

/// `openxr_from_canonical`: the fixed rotation between the two local frames.
pub fn canonical_in_openxr(which: Tracked) -> Quat {
    match which {
        Tracked::Head => Quat::from_rotation_y(PI),
        Tracked::LeftWrist => Quat::from_rotation_y(FRAC_PI_2),
        Tracked::RightWrist => Quat::from_rotation_y(-FRAC_PI_2),
    }
}

/// An OpenXR orientation as nemo's canonical one.
pub fn to_canonical(which: Tracked, openxr: Quat) -> Quat {
    (openxr * canonical_in_openxr(which)).normalize()
}

/// A canonical orientation as OpenXR reports it.
pub fn to_openxr(which: Tracked, canonical: Quat) -> Quat {
    (canonical * canonical_in_openxr(which).conjugate()).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    #[test]
    fn view_forward_is_head_forward() {
        // A view pose looking along stage −Z is a head looking along −Z too.
        let head = to_canonical(Tracked::Head, Quat::IDENTITY);
        assert!((head * Vec3::Z).abs_diff_eq(-Vec3::Z, 1e-6));
        assert!((head * Vec3::Y).abs_diff_eq(Vec3::Y, 1e-6));
        // The wearer's left (+X of the head) is the view's −X.
        assert!((head * Vec3::X).abs_diff_eq(-Vec3::X, 1e-6));
    }

    #[test]
    fn fingers_point_where_openxr_says() {
        // OpenXR: fingers along the joint's −Z. Canonical: left fingers +X, right fingers −X.
        let xr = Quat::from_rotation_x(0.4) * Quat::from_rotation_y(1.1);
        let fingers = xr * -Vec3::Z;
        let back = xr * Vec3::Y;
        let left = to_canonical(Tracked::LeftWrist, xr);
        let right = to_canonical(Tracked::RightWrist, xr);
        assert!((left * Vec3::X).abs_diff_eq(fingers, 1e-5));
        assert!((right * -Vec3::X).abs_diff_eq(fingers, 1e-5));
        assert!((left * Vec3::Y).abs_diff_eq(back, 1e-5) && (right * Vec3::Y).abs_diff_eq(back, 1e-5));
    }

    #[test]
    fn round_trip() {
        let q = Quat::from_euler(glam::EulerRot::ZXY, 0.3, -1.2, 2.0);
        for w in [Tracked::Head, Tracked::LeftWrist, Tracked::RightWrist] {
            assert!(to_openxr(w, to_canonical(w, q)).dot(q).abs() > 1.0 - 1e-6);
        }
    }
}
