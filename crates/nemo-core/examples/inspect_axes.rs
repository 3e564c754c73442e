use nemo_core::bvh::read_bvh;
use nemo_core::retarget::retarget;
use nemo_core::rotation::quat_to_axis_angle;
use nemo_core::skeleton::Skeleton;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let src_name = std::env::args().nth(2).unwrap();
    let j: usize = std::env::args().nth(3).unwrap().parse().unwrap();
    let bvh = read_bvh(std::path::Path::new(&path)).unwrap();
    let r = retarget(&bvh, &Skeleton::neutral(), &path).unwrap();
    let s = bvh.joint_index(&src_name).unwrap();
    let (mut sx, mut st, mut cx, mut ct) = (0.0, 0.0, 0.0, 0.0);
    let mut axis_sum = glam::Vec3::ZERO;
    for f in 0..r.motion.len() {
        let (q, _) = bvh.local(s, Some(f + r.first_source_frame));
        let v = quat_to_axis_angle(q);
        if v.length() > 0.35 {
            sx += v.x.abs();
            st += v.length();
        }
        let c = quat_to_axis_angle(r.motion.poses[f].local_rotations[j]);
        if c.length() > 0.35 {
            cx += c.x.abs();
            ct += c.length();
            axis_sum += c;
        }
    }
    println!("source x-share {:.2}  canonical x-share {:.2} mean axis {:?}", sx / st, cx / ct, axis_sum.normalize());
}
