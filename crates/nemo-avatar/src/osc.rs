//! Full-body trackers over OSC, as VRChat's "OSC Trackers" interface reads them: up to eight
//! `/tracking/trackers/N/position` and `/rotation` (three floats each) and the head reference
//! `/tracking/trackers/head/position` and `/rotation`, in Unity's world — left-handed, +Y up,
//! metres — with rotations as Euler angles in degrees that Unity applies Z, then X, then Y.
//!
//! **Frames.** nemo's body is in OpenXR's stage space: right-handed, +Y up, −Z forward. Unity's
//! is the same with Z flipped, `S = diag(1, 1, −1)`: a position maps to `S p`, a rotation `R` to
//! `S R S`, which for a quaternion is `(x, y, z, w) → (−x, −y, z, w)`. Unity's
//! `Quaternion.Euler(x, y, z)` is the rotation `Ry(y) · Rx(x) · Rz(z)` (Z applied first), so the
//! three floats are that decomposition of the Unity quaternion, in degrees.
//!
//! **Trackers** (VRChat's eight: hip, chest, two feet, two knees, two elbows): the pelvis, the
//! chest (spine3), the ankles, the knees and the elbows of NeMo-22, each with its joint's world
//! rotation; VRChat calibrates the offset between each tracker and its bone, so only consistency
//! matters. Their numbers are fixed by kind (hip 1, chest 2, feet 3–4, knees 5–6, elbows 7–8),
//! so a user who sends fewer keeps the same ones.

use std::time::SystemTime;

use glam::{EulerRot, Quat, Vec3};
use nemo_core::headset::Pose6;
use nemo_core::model::BodyPose;
use nemo_core::skeleton::{JOINT_COUNT, PARENTS, joint};
use rosc::{OscBundle, OscMessage, OscPacket, OscTime, OscType};

/// VRChat's default OSC input port.
pub const VRCHAT_OSC_PORT: u16 = 9000;

/// One of VRChat's eight tracker roles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Tracker {
    Hip,
    Chest,
    LeftFoot,
    RightFoot,
    LeftKnee,
    RightKnee,
    LeftElbow,
    RightElbow,
}

impl Tracker {
    pub const ALL: [Tracker; 8] = [
        Tracker::Hip,
        Tracker::Chest,
        Tracker::LeftFoot,
        Tracker::RightFoot,
        Tracker::LeftKnee,
        Tracker::RightKnee,
        Tracker::LeftElbow,
        Tracker::RightElbow,
    ];

    /// Its `/tracking/trackers/N` number.
    pub fn number(self) -> u8 {
        self as u8 + 1
    }

    /// The NeMo-22 joint it follows.
    pub fn joint(self) -> usize {
        match self {
            Self::Hip => joint::PELVIS,
            Self::Chest => joint::SPINE3,
            Self::LeftFoot => joint::LEFT_ANKLE,
            Self::RightFoot => joint::RIGHT_ANKLE,
            Self::LeftKnee => joint::LEFT_KNEE,
            Self::RightKnee => joint::RIGHT_KNEE,
            Self::LeftElbow => joint::LEFT_ELBOW,
            Self::RightElbow => joint::RIGHT_ELBOW,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Hip => "hip",
            Self::Chest => "chest",
            Self::LeftFoot => "left foot",
            Self::RightFoot => "right foot",
            Self::LeftKnee => "left knee",
            Self::RightKnee => "right knee",
            Self::LeftElbow => "left elbow",
            Self::RightElbow => "right elbow",
        }
    }

    /// A comma-separated list of `hip, chest, feet, knees, elbows` (pairs come together), in
    /// tracker order without repeats; an unknown name is an error naming it.
    pub fn parse_list(text: &str) -> Result<Vec<Tracker>, String> {
        let mut out = Vec::new();
        for word in text.split(',').map(str::trim).filter(|w| !w.is_empty()) {
            let add: &[Tracker] = match word.to_ascii_lowercase().as_str() {
                "hip" | "hips" => &[Self::Hip],
                "chest" => &[Self::Chest],
                "feet" | "foot" => &[Self::LeftFoot, Self::RightFoot],
                "knees" | "knee" => &[Self::LeftKnee, Self::RightKnee],
                "elbows" | "elbow" => &[Self::LeftElbow, Self::RightElbow],
                other => return Err(format!("unknown tracker '{other}': use hip, chest, feet, knees, elbows")),
            };
            out.extend_from_slice(add);
        }
        out.sort();
        out.dedup();
        if out.is_empty() {
            return Err("no trackers chosen: use hip, chest, feet, knees, elbows".into());
        }
        Ok(out)
    }
}

/// OpenXR stage position → Unity world position.
pub fn unity_position(p: Vec3) -> Vec3 {
    Vec3::new(p.x, p.y, -p.z)
}

/// OpenXR stage rotation → Unity rotation (`S R S`).
pub fn unity_rotation(q: Quat) -> Quat {
    Quat::from_xyzw(-q.x, -q.y, q.z, q.w)
}

/// A Unity rotation → the Euler angles `(x, y, z)` in degrees that `Quaternion.Euler` takes.
pub fn unity_euler_deg(q: Quat) -> Vec3 {
    let (y, x, z) = q.normalize().to_euler(EulerRot::YXZ);
    Vec3::new(x.to_degrees(), y.to_degrees(), z.to_degrees())
}

/// The inverse of [`unity_euler_deg`] and [`unity_rotation`]: what a receiver does to get the
/// OpenXR rotation back (the tests check the round trip against nemo's joints).
pub fn openxr_rotation_from_unity_euler_deg(e: Vec3) -> Quat {
    let u = Quat::from_euler(EulerRot::YXZ, e.y.to_radians(), e.x.to_radians(), e.z.to_radians());
    unity_rotation(u)
}

/// World rotations of NeMo-22's joints from a body's local rotations.
pub fn world_rotations(body: &BodyPose) -> [Quat; JOINT_COUNT] {
    let mut world = [Quat::IDENTITY; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        world[j] = match PARENTS[j] {
            Some(p) => (world[p] * body.local_rotations[j]).normalize(),
            None => body.local_rotations[j].normalize(),
        };
    }
    world
}

/// One tracker's pose as sent: Unity position [m] and Euler angles [deg].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerPose {
    pub position: Vec3,
    pub euler_deg: Vec3,
}

fn tracker_pose(position: Vec3, rotation: Quat, scale: f32) -> TrackerPose {
    TrackerPose { position: unity_position(position * scale), euler_deg: unity_euler_deg(unity_rotation(rotation)) }
}

/// What one 60 Hz frame sends: each chosen tracker and the head reference, with positions
/// multiplied by `scale` (1: real-world metres).
pub fn frame_poses(
    body: &BodyPose,
    head: &Pose6,
    trackers: &[Tracker],
    scale: f32,
) -> (Vec<(Tracker, TrackerPose)>, TrackerPose) {
    let world = world_rotations(body);
    let poses =
        trackers.iter().map(|&t| (t, tracker_pose(body.joints_m[t.joint()], world[t.joint()], scale))).collect();
    (poses, tracker_pose(head.position_m, head.rotation, scale))
}

/// The OSC bundle for one frame, timetagged `time`: two messages per tracker and two for the
/// head, three floats each.
pub fn frame_bundle(body: &BodyPose, head: &Pose6, trackers: &[Tracker], scale: f32, time: SystemTime) -> OscPacket {
    let (poses, head_pose) = frame_poses(body, head, trackers, scale);
    let v = |v: Vec3| vec![OscType::Float(v.x), OscType::Float(v.y), OscType::Float(v.z)];
    let mut content = Vec::with_capacity(2 * poses.len() + 2);
    for (t, p) in &poses {
        let n = t.number();
        content.push(OscPacket::Message(OscMessage {
            addr: format!("/tracking/trackers/{n}/position"),
            args: v(p.position),
        }));
        content.push(OscPacket::Message(OscMessage {
            addr: format!("/tracking/trackers/{n}/rotation"),
            args: v(p.euler_deg),
        }));
    }
    content.push(OscPacket::Message(OscMessage {
        addr: "/tracking/trackers/head/position".into(),
        args: v(head_pose.position),
    }));
    content.push(OscPacket::Message(OscMessage {
        addr: "/tracking/trackers/head/rotation".into(),
        args: v(head_pose.euler_deg),
    }));
    let timetag = OscTime::try_from(time).unwrap_or(OscTime { seconds: 0, fractional: 1 });
    OscPacket::Bundle(OscBundle { timetag, content })
}

/// A UDP socket sending each frame's bundle to one receiver: what `nemo live` and the viewer's
/// "Send OSC" run. A failed send (no receiver, a full buffer) is counted, never an error.
#[derive(Debug)]
pub struct OscSender {
    socket: std::net::UdpSocket,
    pub target: std::net::SocketAddr,
    pub trackers: Vec<Tracker>,
    /// Positions are multiplied by this (1: real-world metres).
    pub scale: f32,
    pub sent: u64,
    pub send_errors: u64,
}

impl OscSender {
    pub fn new(target: std::net::SocketAddr, trackers: Vec<Tracker>) -> std::io::Result<Self> {
        let socket = std::net::UdpSocket::bind(if target.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" })?;
        Ok(Self { socket, target, trackers, scale: 1.0, sent: 0, send_errors: 0 })
    }

    /// One frame's bundle, timetagged now.
    pub fn send(&mut self, body: &BodyPose, head: &Pose6) -> Result<(), String> {
        let bytes = encode(&frame_bundle(body, head, &self.trackers, self.scale, SystemTime::now()))?;
        match self.socket.send_to(&bytes, self.target) {
            Ok(_) => self.sent += 1,
            Err(_) => self.send_errors += 1,
        }
        Ok(())
    }
}

/// The bundle's bytes.
pub fn encode(packet: &OscPacket) -> Result<Vec<u8>, String> {
    rosc::encoder::encode(packet).map_err(|e| format!("OSC encoding: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        a.distance(b) < 1e-4
    }

    #[test]
    fn a_tracker_to_the_users_left_is_at_negative_x_in_both_frames() {
        // OpenXR: the user faces −Z, so their left is −X; Unity: faces +Z, left is still −X.
        let p = unity_position(Vec3::new(-0.5, 1.0, 0.0));
        assert!(close(p, Vec3::new(-0.5, 1.0, 0.0)), "{p}");
        // One metre in front of the user: −Z in OpenXR, +Z in Unity.
        assert!(close(unity_position(Vec3::new(0.0, 1.0, -1.0)), Vec3::new(0.0, 1.0, 1.0)));
    }

    #[test]
    fn facing_forward_is_no_rotation_and_a_quarter_turn_left_is_minus_90_about_y() {
        // Facing OpenXR's forward (−Z) is the identity; Unity's forward (+Z) is its identity.
        assert!(close(unity_euler_deg(unity_rotation(Quat::IDENTITY)), Vec3::ZERO));
        // Turned 90° to the left: in OpenXR a +90° rotation about +Y (counter-clockwise seen
        // from above). In Unity (left-handed, positive angles clockwise from above) that is −90° yaw.
        let left = Quat::from_rotation_y(90f32.to_radians());
        let e = unity_euler_deg(unity_rotation(left));
        assert!(close(e, Vec3::new(0.0, -90.0, 0.0)), "{e}");
        // The turned tracker's forward (OpenXR −Z) points at the user's left, −X in both frames.
        let fwd = unity_rotation(left) * Vec3::Z;
        assert!(close(fwd, Vec3::new(-1.0, 0.0, 0.0)), "{fwd}");
    }

    #[test]
    fn unity_euler_angles_apply_z_then_x_then_y() {
        let e = Vec3::new(20.0, 30.0, 40.0);
        // Quaternion.Euler(x, y, z): rotate about Z, then X, then Y (world axes).
        let unity = Quat::from_rotation_y(30f32.to_radians())
            * Quat::from_rotation_x(20f32.to_radians())
            * Quat::from_rotation_z(40f32.to_radians());
        assert!(close(unity_euler_deg(unity), e), "{}", unity_euler_deg(unity));
        let back = openxr_rotation_from_unity_euler_deg(e);
        // f32 acos near 1 resolves about 5e-4 rad; 0.1° is 1.7e-3.
        assert!(back.angle_between(unity_rotation(unity)) < 1e-3, "{}", back.angle_between(unity_rotation(unity)));
    }

    #[test]
    fn tracker_lists_parse_in_tracker_order_and_refuse_unknown_names() {
        assert_eq!(
            Tracker::parse_list("feet,hip").ok(),
            Some(vec![Tracker::Hip, Tracker::LeftFoot, Tracker::RightFoot])
        );
        let all = Tracker::parse_list("hip,chest,feet,knees,elbows").unwrap_or_default();
        assert_eq!(all, Tracker::ALL.to_vec());
        assert_eq!(all.iter().map(|t| t.number()).collect::<Vec<_>>(), (1..=8).collect::<Vec<_>>());
        assert!(Tracker::parse_list("hip,tail").err().is_some_and(|e| e.contains("'tail'")));
        assert!(Tracker::parse_list("").is_err());
    }
}
