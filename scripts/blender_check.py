"""Blender (bpy from PyPI, headless) imports nemo's exports and measures them against nemo's
own numbers (issue 19): the glTF's bones at the first, middle and last frames against the
skin joints' scene positions, the BVH's bones against NeMo-22's FK, after Blender's Y-up to
Z-up conversion (x, y, z) -> (x, -z, y); then renders the imported glTF animation at its
middle frame. Run by scripts/blender_check.sh; prints one line per check and exits 1 when any
bone is more than 1 mm off.

    .cache/bpy/bin/python scripts/blender_check.py DIR   (DIR from examples/export_check.rs)
"""
import json
import sys
from pathlib import Path

import bpy
from mathutils import Vector

TOLERANCE_M = 1e-3
d = Path(sys.argv[1])
expected = json.loads((d / "expected.json").read_text())
print(f"Blender {bpy.app.version_string}")


def to_blender(p):
    """glTF/BVH Y-up -> Blender Z-up, as both importers convert by default."""
    return Vector((p[0], -p[2], p[1]))


def armature():
    arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    assert len(arms) == 1, f"expected one armature, found {len(arms)}"
    return arms[0]


def worst_offset(arm, frame, want, scale, frame_of):
    bpy.context.scene.frame_set(frame_of(frame))
    bpy.context.view_layer.update()
    worst, name_worst = 0.0, None
    for name, p in want.items():
        pb = arm.pose.bones.get(name)
        assert pb is not None, f"no bone {name} in the import"
        got = arm.matrix_world @ pb.head
        off = (got - to_blender(p) * scale).length / scale
        if off > worst:
            worst, name_worst = off, name
    return worst, name_worst


failures = 0
# glTF: times are seconds; with the scene at 60 fps the importer keys time t at frame t*60 (+1
# when the import starts at frame 1, which Blender 4.5's does not by default: checked below).
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.context.scene.render.fps = 60
bpy.ops.import_scene.gltf(filepath=str(d / "body.glb"))
arm = armature()
if arm.animation_data is None or arm.animation_data.action is None:
    print("glTF: the import has no action on the armature")
    sys.exit(1)
start = int(arm.animation_data.action.frame_range[0])
print(f"glTF: imported '{arm.animation_data.action.name}', frames {tuple(int(f) for f in arm.animation_data.action.frame_range)}")
for s in expected["samples"]:
    worst, bone = worst_offset(arm, s["frame"], s["gltf_scene_m"], 1.0, lambda k: start + k)
    ok = worst <= TOLERANCE_M
    failures += not ok
    print(f"glTF frame {s['frame']:5d}: worst bone {bone} {worst * 1000:.3f} mm {'ok' if ok else 'FAIL'}")

# Render the middle frame of the imported animation (Cycles on the CPU: no GPU, no display).
# The mannequin colours its parts by vertex colour, which Blender's imported material does not
# read by default: give the character one plain material for the picture.
body = bpy.data.materials.new("nemo-body")
body.use_nodes = True
body.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.42, 0.5, 0.62, 1)
for o in bpy.context.scene.objects:
    if o.type == "MESH":
        o.data.materials.clear()
        o.data.materials.append(body)
scene = bpy.context.scene
scene.frame_set(start + expected["samples"][1]["frame"])
heads = [arm.matrix_world @ b.head for b in arm.pose.bones]
hips = sum(heads, Vector()) / len(heads) + Vector((0, 0, 0.1))
bpy.ops.object.camera_add(location=hips + Vector((2.7, -3.9, 0.7)))
cam = bpy.context.object
cam.rotation_euler = (hips - cam.location).to_track_quat("-Z", "Y").to_euler()
scene.camera = cam
bpy.ops.object.light_add(type="SUN", location=(0, 0, 10), rotation=(0.9, 0.2, 0.6))
bpy.context.object.data.energy = 4.0
bpy.ops.mesh.primitive_plane_add(size=8, location=(hips.x, hips.y, 0))
world = bpy.data.worlds.new("sky")
world.use_nodes = True
world.node_tree.nodes["Background"].inputs[0].default_value = (0.75, 0.8, 0.88, 1)
scene.world = world
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 16
scene.render.resolution_x, scene.render.resolution_y = 640, 400
scene.render.filepath = str(d / "blender-render.png")
bpy.ops.render.render(write_still=True)
print(f"rendered {scene.render.filepath}")

# BVH: frame_start 1 keys BVH frame k at Blender frame k + 1; centimetres at global_scale 1.
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=str(d / "body.bvh"), global_scale=1.0, frame_start=1, use_fps_scale=False,
                        update_scene_fps=True, rotate_mode="NATIVE", axis_forward="-Z", axis_up="Y")
arm = armature()
print(f"BVH: imported {len(arm.pose.bones)} bones at {bpy.context.scene.render.fps} fps")
for s in expected["samples"]:
    # Centimetres: the tolerance is 1 mm = 0.1 units.
    worst, bone = worst_offset(arm, s["frame"], s["bvh_cm"], 1.0, lambda k: k + 1)
    worst_m = worst / 100.0
    ok = worst_m <= TOLERANCE_M
    failures += not ok
    print(f"BVH  frame {s['frame']:5d}: worst bone {bone} {worst_m * 1000:.3f} mm {'ok' if ok else 'FAIL'}")
sys.exit(1 if failures else 0)
