//! BVH text of any content, then every frame's world transforms (what retargeting reads).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(bvh) = nemo_core::bvh::parse_bvh(text, "fuzz.bvh") {
        for f in 0..bvh.frame_count().min(8) {
            let _ = bvh.world(Some(f));
        }
        let _ = bvh.world(None);
    }
});
