#!/usr/bin/env bash
# The exports checked by the tools people use (issue 19): `nemo run --out X.glb|.gltf|.bvh` on
# the demo log with the mannequin and both CC0 avatars in ../shared/assets, every glTF passed
# through the Khronos glTF Validator (0 errors and 0 warnings required). The BVH round trip and
# the glTF's animation against the skin are cargo tests (crates/nemo-avatar/tests/export.rs);
# Blender's check is scripts/blender_check.sh (heavy: not in CI).
set -euo pipefail
cd "$(dirname "$0")/.."
shared=${NEMO_SHARED:-../shared}
out=.cache/export-check
mkdir -p "$out"
nemo=./target/release/nemo
run() { "$nemo" run --weights weights/nemo.pt --log demo/walk-ht.nemolog --threads 1 "$@" >/dev/null; }
run --out "$out/mannequin.glb" --with-ground-truth
run --out "$out/mannequin.gltf"
run --out "$out/walk-ht.bvh"
for a in male female; do
  run --out "$out/quaternius-$a.glb" --avatar "$shared/assets/quaternius-human-$a.glb" --with-ground-truth
done
node scripts/validate_gltf.cjs "$out"/*.glb "$out"/*.gltf
