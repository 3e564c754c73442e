//! The BVH reader: valid files in their variants, and one test per malformed case, each
//! checking the line the error names and what it says.

use glam::{Quat, Vec3};

use super::{Channel, parse_bvh};

const VALID: &str = "HIERARCHY
ROOT hip
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
  JOINT leg
  {
    OFFSET 2 -1 0
    CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 90 3 90 0 0 0 0 0 2 -1 0 0 0 0
0 0 0 0 0 0 10 20 30 5 5 5 0 0 0
";

fn err(text: &str) -> (usize, String) {
    match parse_bvh(text, "clip.bvh") {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => {
            let shown = e.to_string();
            assert!(shown.starts_with(&format!("clip.bvh:{}: ", e.line)), "error names file and line: {shown}");
            (e.line, e.message)
        }
    }
}

/// VALID with the `n`-th line (1-based) replaced.
fn with_line(n: usize, replacement: &str) -> String {
    VALID.lines().enumerate().map(|(i, l)| if i + 1 == n { replacement } else { l }).collect::<Vec<_>>().join("\n")
}

#[test]
fn parses_hierarchy_channels_end_sites_and_frames() {
    let bvh = parse_bvh(VALID, "clip.bvh").expect("valid");
    assert_eq!(bvh.joints.len(), 3);
    assert_eq!(bvh.channel_count, 15);
    assert_eq!(bvh.frame_count(), 2);
    assert!((bvh.fps() - 30.0).abs() < 1e-3);
    assert_eq!(bvh.joints[1].parent, Some(0));
    assert_eq!(bvh.joints[2].parent, Some(0));
    assert_eq!(bvh.joints[1].end_site, Some(Vec3::new(0.0, 5.0, 0.0)));
    assert_eq!(bvh.joints[2].channels[3], Channel::Yrotation);
    assert_eq!(bvh.joints[2].first_channel, 9);
}

#[test]
fn rotation_channels_compose_in_listed_order() {
    let bvh = parse_bvh(VALID, "clip.bvh").expect("valid");
    // spine: X Y Z order, (10, 20, 30) degrees -> Rx * Ry * Rz.
    let (spine, _) = bvh.local(1, Some(1));
    let want = Quat::from_rotation_x(10f32.to_radians())
        * Quat::from_rotation_y(20f32.to_radians())
        * Quat::from_rotation_z(30f32.to_radians());
    assert!(spine.dot(want).abs() > 1.0 - 1e-6);
    // hip: Z X Y order with Z = 90 at frame 0.
    let (hip, t) = bvh.local(0, Some(0));
    assert!(hip.dot(Quat::from_rotation_z(90f32.to_radians())).abs() > 1.0 - 1e-6);
    assert_eq!(t, Vec3::new(1.0, 90.0, 3.0));
}

#[test]
fn position_channels_replace_the_offset() {
    let bvh = parse_bvh(VALID, "clip.bvh").expect("valid");
    let (_, leg_t) = bvh.local(2, Some(1));
    assert_eq!(leg_t, Vec3::new(5.0, 5.0, 5.0));
    let world = bvh.world(Some(0));
    // hip rotated 90 deg about Z at (1, 90, 3); spine offset (0, 10, 0) -> (-10, 0, 0) rotated.
    assert!(world[1].position.abs_diff_eq(Vec3::new(1.0 - 10.0, 90.0, 3.0), 1e-4), "{}", world[1].position);
    // the zero pose uses OFFSETs only.
    let rest = bvh.world(None);
    assert_eq!(rest[2].position, Vec3::new(2.0, -1.0, 0.0));
}

#[test]
fn empty_file() {
    let (line, msg) = err("");
    assert_eq!(line, 1);
    assert!(msg.contains("empty file"), "{msg}");
}

#[test]
fn missing_hierarchy_keyword() {
    let (line, msg) = err(&with_line(1, "HIERARCHI"));
    assert_eq!(line, 1);
    assert!(msg.contains("expected 'HIERARCHY'"), "{msg}");
}

#[test]
fn missing_root() {
    let (line, msg) = err(&with_line(2, "JOINT hip"));
    assert_eq!(line, 2);
    assert!(msg.contains("expected 'ROOT'"), "{msg}");
}

#[test]
fn offset_not_a_number() {
    let (line, msg) = err(&with_line(8, "    OFFSET 0 ten 0"));
    assert_eq!(line, 8);
    assert!(msg.contains("OFFSET of joint 'spine' y") && msg.contains("'ten'"), "{msg}");
}

#[test]
fn offset_not_finite() {
    let (line, msg) = err(&with_line(8, "    OFFSET 0 NaN 0"));
    assert_eq!(line, 8);
    assert!(msg.contains("not finite"), "{msg}");
}

#[test]
fn channel_count_out_of_range() {
    let (line, msg) = err(&with_line(9, "    CHANNELS 7 Xrotation Yrotation Zrotation"));
    assert_eq!(line, 9);
    assert!(msg.contains("channel count from 0 to 6") && msg.contains("'7'"), "{msg}");
}

#[test]
fn unknown_channel_name() {
    let (line, msg) = err(&with_line(9, "    CHANNELS 3 Xrotation Wrotation Zrotation"));
    assert_eq!(line, 9);
    assert!(msg.contains("channel name") && msg.contains("'Wrotation'"), "{msg}");
}

#[test]
fn repeated_channel() {
    let (line, msg) = err(&with_line(9, "    CHANNELS 3 Xrotation Xrotation Zrotation"));
    assert_eq!(line, 9);
    assert!(msg.contains("repeated"), "{msg}");
}

#[test]
fn unexpected_keyword_in_joint() {
    let (line, msg) = err(&with_line(10, "    Ending Site"));
    assert_eq!(line, 10);
    assert!(msg.contains("expected 'JOINT', 'End Site' or '}'") && msg.contains("'Ending'"), "{msg}");
}

#[test]
fn end_without_site() {
    let (line, msg) = err(&with_line(10, "    End Point"));
    assert_eq!(line, 10);
    assert!(msg.contains("expected 'End Site'"), "{msg}");
}

#[test]
fn unclosed_hierarchy() {
    let text: String = VALID.lines().take(14).collect::<Vec<_>>().join("\n");
    let (line, msg) = err(&text);
    assert_eq!(line, 14);
    assert!(msg.contains("unexpected end of file"), "{msg}");
}

#[test]
fn missing_motion_section() {
    let (line, msg) = err(&with_line(21, "MOTIONS"));
    assert_eq!(line, 21);
    assert!(msg.contains("'MOTION'"), "{msg}");
}

#[test]
fn frame_count_not_a_number() {
    let (line, msg) = err(&with_line(22, "Frames: two"));
    assert_eq!(line, 22);
    assert!(msg.contains("whole number of frames") && msg.contains("'two'"), "{msg}");
}

#[test]
fn frame_time_missing() {
    let (line, msg) = err(&with_line(23, "Frame Rate: 30"));
    assert_eq!(line, 23);
    assert!(msg.contains("'Frame Time:'"), "{msg}");
}

#[test]
fn frame_time_not_positive() {
    let (line, msg) = err(&with_line(23, "Frame Time: 0"));
    assert_eq!(line, 23);
    assert!(msg.contains("frame time must be positive"), "{msg}");
}

#[test]
fn frame_with_too_few_values() {
    let (line, msg) = err(&with_line(25, "0 0 0 0 0 0 10 20 30 5 5 5 0 0"));
    assert_eq!(line, 25);
    assert!(msg.contains("frame 1 has 14 values, expected 15"), "{msg}");
}

#[test]
fn frame_with_too_many_values() {
    let (line, msg) = err(&with_line(24, "1 90 3 90 0 0 0 0 0 2 -1 0 0 0 0 7"));
    assert_eq!(line, 24);
    assert!(msg.contains("frame 0 has 16 values, expected 15"), "{msg}");
}

#[test]
fn frame_value_not_a_number() {
    let (line, msg) = err(&with_line(25, "0 0 0 0 0 0 10 x 30 5 5 5 0 0 0"));
    assert_eq!(line, 25);
    assert!(msg.contains("frame 1") && msg.contains("Yrotation of joint 'spine'") && msg.contains("'x'"), "{msg}");
}

#[test]
fn frame_value_not_finite() {
    let (line, msg) = err(&with_line(24, "1 inf 3 90 0 0 0 0 0 2 -1 0 0 0 0"));
    assert_eq!(line, 24);
    assert!(msg.contains("Yposition of joint 'hip'") && msg.contains("not finite"), "{msg}");
}

#[test]
fn truncated_motion() {
    let text: String = VALID.lines().take(24).collect::<Vec<_>>().join("\n");
    let (line, msg) = err(&text);
    assert_eq!(line, 24);
    assert!(msg.contains("truncated motion: the header declares 2 frames, found 1"), "{msg}");
}

#[test]
fn more_frames_than_declared() {
    let text = format!("{VALID}0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n");
    let (line, msg) = err(&text);
    assert_eq!(line, 26);
    assert!(msg.contains("more motion lines than the 2 frames"), "{msg}");
}

#[test]
fn two_roots() {
    let text = VALID.replace("MOTION", "ROOT other\n{\n OFFSET 0 0 0\n CHANNELS 0\n}\nMOTION");
    let (line, msg) = err(&text);
    assert_eq!(line, 21);
    assert!(msg.contains("only one ROOT"), "{msg}");
}

#[test]
fn unreadable_file_is_an_error_naming_it() {
    let e = super::read_bvh(std::path::Path::new("/nonexistent/clip.bvh")).expect_err("missing file");
    assert!(e.to_string().starts_with("/nonexistent/clip.bvh:0: cannot read file"), "{e}");
}

// Bounds: what a well-formed header may declare never decides what is allocated.

#[test]
fn a_billion_declared_frames_are_refused_before_any_allocation() {
    let (line, message) = err(&with_line(22, "Frames: 1000000000"));
    assert_eq!(line, 22);
    assert!(message.contains("1000000000 frames") && message.contains("hours"), "{message}");
    // Within the duration bound but far beyond the file: the frames present bound the memory.
    let (line, message) = err(&with_line(22, "Frames: 2000000"));
    assert_eq!(line, 25);
    assert!(message.contains("truncated motion"), "{message}");
}

#[test]
fn frame_times_outside_10_khz_to_1_hz_are_refused() {
    for time in ["1e-9", "1e30", "5"] {
        let (line, message) = err(&with_line(23, &format!("Frame Time: {time}")));
        assert_eq!(line, 23, "{time}");
        assert!(message.contains("outside"), "{time}: {message}");
    }
}

#[test]
fn deep_nesting_is_refused_without_exhausting_the_stack() {
    let depth = 100_000;
    let mut text = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n");
    for i in 0..depth {
        text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n"));
    }
    text.push_str(&"}\n".repeat(depth + 1));
    text.push_str("MOTION\nFrames: 0\nFrame Time: 0.01\n");
    let (line, message) = err(&text);
    assert!(message.contains("nested more than"), "{message}");
    assert_eq!(line, 6 + 4 * (super::parse::MAX_BVH_DEPTH - 1), "{message}");
}

#[test]
fn too_many_joints_are_refused() {
    let mut text = String::from("HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n");
    for i in 0..3000 {
        text.push_str(&format!("JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 0\n}}\n"));
    }
    text.push_str("}\nMOTION\nFrames: 0\nFrame Time: 0.01\n");
    let (_, message) = err(&text);
    assert!(message.contains("more than 2048 joints"), "{message}");
}

#[test]
fn a_byte_order_mark_crlf_tabs_and_trailing_blank_lines_are_accepted() {
    let windows = format!("\u{feff}{}\r\n\r\n", VALID.replace('\n', "\r\n").replace("  ", "\t"));
    assert_eq!(
        parse_bvh(&windows, "clip.bvh").unwrap_or_else(|e| panic!("{e}")),
        parse_bvh(VALID, "x").expect("valid")
    );
}
