//! Rotation utilities on glam: quaternions, matrices, axis-angle, and the continuous 6D
//! representation of Zhou et al. (CVPR 2019).
//!
//! 6D layout: the first two *columns* of the rotation matrix, column 0 first —
//! `[m00, m10, m20, m01, m11, m21]` — as AvatarPoser and HMD-NeMo use it. Decoding
//! orthonormalises them with Gram–Schmidt and takes the cross product as column 2.

use glam::{Mat3, Quat, Vec3};

/// A rotation as the first two columns of its matrix, column 0 first.
pub type Rot6d = [f32; 6];

/// Encode a rotation matrix as 6D.
pub fn mat3_to_6d(m: Mat3) -> Rot6d {
    [m.x_axis.x, m.x_axis.y, m.x_axis.z, m.y_axis.x, m.y_axis.y, m.y_axis.z]
}

/// Encode a quaternion as 6D.
pub fn quat_to_6d(q: Quat) -> Rot6d {
    mat3_to_6d(Mat3::from_quat(q))
}

/// Decode 6D with Gram–Schmidt: `b1 = normalize(a1)`, `b2 = normalize(a2 − (b1·a2) b1)`,
/// `b3 = b1 × b2`. Degenerate input (zero or parallel columns) falls back to the nearest
/// well-defined frame rather than producing NaN.
pub fn rot6d_to_mat3(r: &Rot6d) -> Mat3 {
    let a1 = Vec3::new(r[0], r[1], r[2]);
    let a2 = Vec3::new(r[3], r[4], r[5]);
    let b1 = a1.try_normalize().unwrap_or(Vec3::X);
    let b2 = (a2 - b1.dot(a2) * b1).try_normalize().unwrap_or_else(|| b1.any_orthonormal_vector());
    Mat3::from_cols(b1, b2, b1.cross(b2))
}

/// Decode 6D to a unit quaternion.
pub fn rot6d_to_quat(r: &Rot6d) -> Quat {
    Quat::from_mat3(&rot6d_to_mat3(r)).normalize()
}

/// Axis-angle vector (axis × angle in radians, angle in [0, π]) of a quaternion.
pub fn quat_to_axis_angle(q: Quat) -> Vec3 {
    // Take the hemisphere with w ≥ 0 so the angle lies in [0, π].
    let q = if q.w < 0.0 { -q } else { q }.normalize();
    let v = Vec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 {
        return Vec3::ZERO;
    }
    // atan2 keeps full precision at both small angles and angles near π.
    v * (2.0 * s.atan2(q.w) / s)
}

/// Quaternion of an axis-angle vector.
pub fn axis_angle_to_quat(v: Vec3) -> Quat {
    let angle = v.length();
    if angle < 1e-12 { Quat::IDENTITY } else { Quat::from_axis_angle(v / angle, angle) }
}

/// The rotation whose frame has `primary` as its first basis direction `a` and `secondary`
/// (made orthogonal to it) as its second `b`: maps the reference pair onto the given pair.
/// `frame_from_pair(a, b)` has columns [a, b', a × b'].
pub fn frame_from_pair(primary: Vec3, secondary: Vec3) -> Option<Mat3> {
    let a = primary.try_normalize()?;
    let b = (secondary - a.dot(secondary) * a).try_normalize()?;
    Some(Mat3::from_cols(a, b, a.cross(b)))
}

/// Rotation about +Y (the vertical axis) by `yaw_rad`.
pub fn yaw_quat(yaw_rad: f32) -> Quat {
    Quat::from_rotation_y(yaw_rad)
}

/// Heading of an orientation: the yaw angle [rad] of its forward axis (+Z) projected on the
/// floor, measured from +Z toward +X. `None` when forward is (nearly) vertical.
pub fn heading_yaw_rad(q: Quat) -> Option<f32> {
    let f = q * Vec3::Z;
    let horizontal = f.x.hypot(f.z);
    (horizontal > 1e-6).then(|| f.x.atan2(f.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn quat_strategy() -> impl Strategy<Value = Quat> {
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
            .prop_filter("non-zero", |(x, y, z, w)| x * x + y * y + z * z + w * w > 1e-2)
            .prop_map(|(x, y, z, w)| Quat::from_xyzw(x, y, z, w).normalize())
    }

    fn same_rotation(a: Quat, b: Quat) -> f32 {
        // Angle of a⁻¹b, robust to the q / −q double cover and precise near zero.
        let d = a.conjugate() * b;
        2.0 * Vec3::new(d.x, d.y, d.z).length().atan2(d.w.abs())
    }

    proptest! {
        #[test]
        fn six_d_round_trip(q in quat_strategy()) {
            let back = rot6d_to_quat(&quat_to_6d(q));
            prop_assert!(same_rotation(q, back) < 1e-3);
        }

        #[test]
        fn axis_angle_round_trip(q in quat_strategy()) {
            let v = quat_to_axis_angle(q);
            prop_assert!(v.length() <= std::f32::consts::PI + 1e-5);
            prop_assert!(same_rotation(q, axis_angle_to_quat(v)) < 1e-3);
        }

        #[test]
        fn gram_schmidt_recovers_a_rotation_from_noisy_columns(q in quat_strategy(), n in prop::array::uniform6(-0.05f32..0.05)) {
            let mut r = quat_to_6d(q);
            for (v, e) in r.iter_mut().zip(n) { *v += e; }
            let m = rot6d_to_mat3(&r);
            prop_assert!((m.determinant() - 1.0).abs() < 1e-4);
            prop_assert!((m.transpose() * m - Mat3::IDENTITY).abs_diff_eq(Mat3::ZERO, 1e-4));
            prop_assert!(same_rotation(q, Quat::from_mat3(&m)) < 0.2);
        }

        #[test]
        fn heading_of_pure_yaw_is_the_yaw(yaw in -3.1f32..3.1) {
            let h = heading_yaw_rad(yaw_quat(yaw)).unwrap_or(f32::NAN);
            prop_assert!((h - yaw).abs() < 1e-4);
        }
    }

    #[test]
    fn six_d_layout_is_column_major() {
        let m = Mat3::from_cols(Vec3::new(1.0, 2.0, 3.0), Vec3::new(4.0, 5.0, 6.0), Vec3::ZERO);
        assert_eq!(mat3_to_6d(m), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn degenerate_6d_decodes_to_a_rotation() {
        for r in [[0.0; 6], [1.0, 0.0, 0.0, 2.0, 0.0, 0.0]] {
            let m = rot6d_to_mat3(&r);
            assert!((m.determinant() - 1.0).abs() < 1e-5, "{r:?}");
        }
    }
}
