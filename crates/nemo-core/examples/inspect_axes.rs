use nemo_core::bvh::read_bvh;
use nemo_core::retarget::rig::{BANDAI_NAMCO, canonical_reference_axis};
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let frame: usize = std::env::args().nth(2).unwrap().parse().unwrap();
    let bvh = read_bvh(std::path::Path::new(&path)).unwrap();
    let world = bvh.world(Some(frame));
    for (j, name) in BANDAI_NAMCO.joints.iter().enumerate() {
        let Some(name) = name else { println!("{j} none"); continue };
        let s = bvh.joint_index(name).unwrap();
        let v = world[s].rotation.conjugate() * canonical_reference_axis(j);
        println!("{j} {name} {:.2} {:.2} {:.2}  pos {:.1?}", v.x, v.y, v.z, world[s].position);
    }
}
