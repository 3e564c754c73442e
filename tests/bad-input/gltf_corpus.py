"""The glTF part of the bad-input corpus (tests/bad-input/gltf/) and one good humanoid
(good/humanoid.glb): avatars as an exporter might break them. Called by make_corpus.py;
standard library only. Each bad file starts from the same small, valid humanoid — NeMo-22's
bones under Unreal-mannequin names, one small triangle per bone — and breaks one thing."""
import copy
import json
import math
import struct

NAMES = ["pelvis", "thigh_l", "thigh_r", "spine_01", "calf_l", "calf_r", "spine_02", "foot_l", "foot_r",
         "spine_03", "ball_l", "ball_r", "neck_01", "clavicle_l", "clavicle_r", "head", "upperarm_l",
         "upperarm_r", "lowerarm_l", "lowerarm_r", "hand_l", "hand_r"]
PARENTS = [None, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
# NeMo-22's rest offsets (crates/nemo-core/src/skeleton.rs), metres, Y up, facing +Z.
OFFSETS = [[0.0, 0.95, 0.0], [0.07, -0.09, 0.0], [-0.07, -0.09, 0.0], [0.0, 0.11, -0.02], [0.035, -0.385, 0.0],
           [-0.035, -0.385, 0.0], [0.0, 0.135, 0.015], [-0.01, -0.40, -0.04], [0.01, -0.40, -0.04],
           [0.0, 0.055, 0.0], [0.025, -0.055, 0.125], [-0.025, -0.055, 0.125], [0.0, 0.215, -0.035],
           [0.075, 0.12, -0.035], [-0.075, 0.12, -0.035], [0.0, 0.08, 0.045], [0.095, 0.03, -0.01],
           [-0.095, 0.03, -0.01], [0.26, 0.0, -0.02], [-0.26, 0.0, -0.02], [0.25, 0.0, 0.0], [-0.25, 0.0, 0.0]]


def world_positions():
    out = []
    for j, o in enumerate(OFFSETS):
        p = PARENTS[j]
        out.append(list(o) if p is None else [out[p][k] + o[k] for k in range(3)])
    return out


class Humanoid:
    """Arrays of a valid skinned humanoid; tests change them, then `glb()` packs them."""

    def __init__(self):
        world = world_positions()
        self.positions, self.normals, self.joints, self.weights = [], [], [], []
        for j, p in enumerate(world):
            for d in ([0.02, 0, 0], [0, 0.02, 0], [0, 0, 0.02]):
                self.positions.append([p[k] + d[k] for k in range(3)])
                self.normals.append([0.0, 0.0, 1.0])
                self.joints.append([j, 0, 0, 0])
                self.weights.append([1.0, 0.0, 0.0, 0.0])
        self.indices = list(range(len(self.positions)))
        # Column-major inverse bind matrices: translations by minus the rest positions.
        self.inverse_binds = [[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -p[0], -p[1], -p[2], 1] for p in world]
        self.names = list(NAMES)
        self.edit_json = None  # a function(root) applied last

    def parts(self):
        """(json root, binary buffer)."""
        views, accessors, bin_ = [], [], bytearray()

        def push(data, component, count, kind):
            while len(bin_) % 4:
                bin_.append(0)
            views.append({"buffer": 0, "byteOffset": len(bin_), "byteLength": len(data)})
            bin_.extend(data)
            accessors.append({"bufferView": len(views) - 1, "componentType": component, "count": count, "type": kind})
            return len(accessors) - 1

        flat = lambda rows: [x for r in rows for x in r]
        n = len(self.positions)
        pos = push(struct.pack(f"<{3 * n}f", *flat(self.positions)), 5126, n, "VEC3")
        # glTF requires POSITION's bounds (a NaN vertex cannot be written in them: JSON has no NaN).
        finite = [p for p in self.positions if all(math.isfinite(x) for x in p)]
        accessors[pos]["min"] = [min(p[k] for p in finite) for k in range(3)]
        accessors[pos]["max"] = [max(p[k] for p in finite) for k in range(3)]
        nor = push(struct.pack(f"<{3 * len(self.normals)}f", *flat(self.normals)), 5126, len(self.normals), "VEC3")
        jnt = push(struct.pack(f"<{4 * len(self.joints)}H", *flat(self.joints)), 5123, len(self.joints), "VEC4")
        wgt = push(struct.pack(f"<{4 * len(self.weights)}f", *flat(self.weights)), 5126, len(self.weights), "VEC4")
        idx = push(struct.pack(f"<{len(self.indices)}I", *self.indices), 5125, len(self.indices), "SCALAR")
        ibm = push(struct.pack(f"<{16 * len(self.inverse_binds)}f", *flat(self.inverse_binds)), 5126,
                   len(self.inverse_binds), "MAT4")
        nodes = []
        for j, name in enumerate(self.names):
            node = {"name": name, "translation": OFFSETS[j]}
            children = [c for c in range(len(NAMES)) if PARENTS[c] == j]
            if children:
                node["children"] = children
            nodes.append(node)
        nodes.append({"name": "body", "mesh": 0, "skin": 0})
        root = {
            "asset": {"version": "2.0", "generator": "nemo bad-input corpus"},
            "scene": 0,
            "scenes": [{"nodes": [0, len(NAMES)]}],
            "nodes": nodes,
            "skins": [{"joints": list(range(len(NAMES))), "inverseBindMatrices": ibm}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nor, "JOINTS_0": jnt,
                                                        "WEIGHTS_0": wgt}, "indices": idx}]}],
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{"byteLength": len(bin_)}],
        }
        if self.edit_json:
            self.edit_json(root)
        return root, bytes(bin_)

    def glb(self):
        root, bin_ = self.parts()
        return glb(json.dumps(root).encode(), bin_)


def glb(json_bytes, bin_=None):
    json_bytes += b" " * (-len(json_bytes) % 4)
    chunks = struct.pack("<I", len(json_bytes)) + b"JSON" + json_bytes
    if bin_ is not None:
        bin_ += b"\0" * (-len(bin_) % 4)
        chunks += struct.pack("<I", len(bin_)) + b"BIN\0" + bin_
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def gltfs(write):
    """`write(kind, name, data, *expected substrings)` as make_corpus.py defines it."""
    good = Humanoid()
    write("good", "humanoid.glb", good.glb())

    def variant(name, change, *expect):
        h = Humanoid()
        change(h)
        write("gltf", name, h.glb(), *expect)

    def edit(f):
        def change(h):
            h.edit_json = f
        return change

    def setitem(seq, index, value):
        seq[index] = value

    # Not glTF at all, or a container cut short.
    write("gltf", "empty.glb", b"", "not a valid glTF 2.0 file")
    write("gltf", "text.glb", b"hello, I am not a model\n", "not a valid glTF 2.0 file")
    write("gltf", "truncated.glb", good.glb()[:200], "not a valid glTF 2.0 file")
    write("gltf", "json_garbage.glb", glb(b"{\"asset\": {\"version\": ", b""), "not a valid glTF 2.0 file")
    # Buffers: the binary chunk absent, a file that is not there, an embedded URI, too short.
    root, bin_ = good.parts()
    write("gltf", "bin_chunk_missing.glb", glb(json.dumps(root).encode()), "buffer 0")
    external = copy.deepcopy(root)
    external["buffers"][0]["uri"] = "bin_that_is_not_there.bin"
    write("gltf", "buffer_file_missing.gltf", json.dumps(external), "bin_that_is_not_there.bin", "cannot read")
    data_uri = copy.deepcopy(root)
    data_uri["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA"
    write("gltf", "buffer_data_uri.gltf", json.dumps(data_uri), "buffer 0", "data URIs")
    variant("buffer_shorter_than_declared.glb", edit(lambda r: r["buffers"][0].update(byteLength=r["buffers"][0]["byteLength"] + 4096)),
            "buffer 0 holds")
    # Accessors that promise more than their views hold, or point nowhere.
    variant("accessor_count_huge.glb", edit(lambda r: r["accessors"][0].update(count=2_000_000_000)), "accessor 0")
    variant("view_past_buffer.glb", edit(lambda r: r["bufferViews"][0].update(byteOffset=10_000_000)), "buffer view 0")
    variant("accessor_missing.glb", edit(lambda r: r["meshes"][0]["primitives"][0]["attributes"].update(POSITION=99)),
            "not a valid glTF 2.0 file", "accessor")
    # Attributes of a type glTF does not allow there (the gltf reader assumed them: a fuzzer find).
    variant("joints_are_floats.glb", edit(lambda r: r["meshes"][0]["primitives"][0]["attributes"].update(JOINTS_0=1)),
            "JOINTS_0", "accessor 1")
    variant("indices_are_floats.glb", edit(lambda r: r["meshes"][0]["primitives"][0].update(indices=0)),
            "indices", "accessor 0")
    variant("positions_are_vec2.glb", edit(lambda r: r["accessors"][0].update(type="VEC2", min=[0, 0], max=[1, 1])),
            "POSITION")
    # Skinning data.
    variant("joint_index_out_of_range.glb", lambda h: setitem(h.joints, 5, [40, 0, 0, 0]), "vertex 5 uses joint 40")
    variant("weights_all_zero.glb", lambda h: setitem(h.weights, 3, [0.0, 0.0, 0.0, 0.0]), "vertex 3 has no positive weight")
    variant("weights_nan.glb", lambda h: setitem(h.weights, 7, [math.nan, 0.0, 0.0, 0.0]), "vertex 7", "weight")
    variant("position_nan.glb", lambda h: setitem(h.positions, 4, [0.0, math.nan, 0.0]), "vertex 4", "POSITION")
    variant("position_huge.glb", lambda h: setitem(h.positions, 9, [0.0, 3e30, 0.0]), "vertex 9", "POSITION")
    variant("index_out_of_range.glb", lambda h: setitem(h.indices, 2, 9999), "index 9999 beyond")
    variant("inverse_bind_singular.glb", lambda h: setitem(h.inverse_binds, 3, [0.0] * 16), "inverse bind matrix of joint 3")
    variant("inverse_bind_nan.glb", lambda h: setitem(h.inverse_binds, 0, [math.nan] * 16), "inverse bind matrix of joint 0")
    variant("normals_fewer_than_positions.glb", lambda h: h.normals.pop(), "attribute counts differ")
    variant("skin_joint_twice.glb", edit(lambda r: r["skins"][0]["joints"].__setitem__(6, 2)), "skin 0 lists node 2 twice")
    variant("skin_without_joints.glb", edit(lambda r: r["skins"][0].update(joints=[])), "skin 0")
    variant("no_skin.glb", edit(lambda r: (r.pop("skins"), r["nodes"][-1].pop("skin"))), "no skin")
    # Hierarchies: a cycle, and skeletons that are no humanoid.
    variant("node_cycle.glb", edit(lambda r: r["nodes"][20].update(children=[0])), "cycle")
    variant("not_a_humanoid.glb", lambda h: setattr(h, "names", [f"bone_{k}" for k in range(len(NAMES))]),
            "not a humanoid", "pelvis")
    variant("left_hand_missing.glb", lambda h: setitem(h.names, 20, "hand_l_twist"), "not a humanoid", "left_wrist")
    identity = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    variant("all_bones_at_one_point.glb", lambda h: setattr(h, "inverse_binds", [identity] * len(NAMES)), "cannot tell up")
