#!/usr/bin/env python3
"""Writes the bad-input corpus (tests/bad-input/{log,line,bvh,checkpoint,gltf}/) and the good
dialect samples (tests/bad-input/good/), plus expected.json: for each bad file, the
substrings its error must contain (file name, line or byte or tensor, field). Standard
library only; nothing from ../shared. Regenerate with

    .venv/bin/python tests/bad-input/make_corpus.py

and commit the result; `tests/bad_input.rs` feeds every file through the library and the CLI.
"""
import json
import struct
import zipfile
import io
from pathlib import Path

from gltf_corpus import gltfs

ROOT = Path(__file__).resolve().parent
EXPECTED = {}

HEADER = {"format": "nemolog", "version": 1, "units": "m", "frame": "openxr-stage", "source": "corpus"}


def frame(t, **over):
    f = {"t": t, "head": {"p": [0.0, 1.6, 0.0], "q": [0.0, 0.0, 0.0, 1.0]},
         "left": {"p": [0.2, 1.0, 0.2], "q": [0.0, 0.0, 0.0, 1.0]}, "right": None}
    f.update(over)
    return f


def dumps(v):
    return json.dumps(v, separators=(",", ":"))


def good_lines(n=4):
    return [dumps(HEADER)] + [dumps(frame(k / 60)) for k in range(n)]


def write(kind, name, data, *expect):
    path = ROOT / kind / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    if kind != "good":
        EXPECTED[f"{kind}/{name}"] = [name, *expect]


def log(name, lines, *expect, end="\n"):
    write("log", name, "\n".join(lines) + end, *expect)


def with_frame(k, text):
    """Good lines with frame k (line k + 2) replaced by raw text."""
    lines = good_lines()
    lines[k + 1] = text
    return lines


def logs():
    log("empty.nemolog", [], ":1:", "empty file", end="")
    log("header_only.nemolog", [dumps(HEADER)], ":1:", "no frames")
    log("not_json.nemolog", ["this is not json"] + good_lines()[1:], ":1:", "not a header line")
    log("format_csv.nemolog", [dumps({**HEADER, "format": "csv"})] + good_lines()[1:], ":1:", "format")
    log("version_2.nemolog", [dumps({**HEADER, "version": 2})] + good_lines()[1:], ":1:", "version")
    log("units_mm.nemolog", [dumps({**HEADER, "units": "mm"})] + good_lines()[1:], ":1:", "units")
    log("fps_zero.nemolog", [dumps({**HEADER, "fps": 0})] + good_lines()[1:], ":1:", "fps")
    log("scenario_xx.nemolog", [dumps({**HEADER, "scenario": "xx"})] + good_lines()[1:], ":1:", "scenario")
    f = frame(1 / 60); del f["t"]
    log("t_missing.nemolog", with_frame(1, dumps(f)), ":3:", "t")
    log("t_string.nemolog", with_frame(1, dumps(frame("0.1"))), ":3:", "t")
    log("t_negative.nemolog", with_frame(0, dumps(frame(-1.0))), ":2:", "t:")
    log("t_absurd.nemolog", with_frame(1, dumps(frame(1e15))), ":3:", "t:")
    log("t_repeated.nemolog", with_frame(2, dumps(frame(1 / 60))), ":4:", "t:", "stands still")
    log("t_backwards.nemolog", with_frame(3, dumps(frame(0.0))), ":5:", "t:", "backwards")
    log("t_nan.nemolog", with_frame(1, dumps(frame(1 / 60)).replace('"t":0.016666666666666666', '"t":NaN')),
        ":3:", "NaN")
    log("t_1e999.nemolog", with_frame(1, dumps(frame(1 / 60)).replace('"t":0.016666666666666666', '"t":1e999')),
        ":3:")
    nan_p = dumps(frame(1 / 60)).replace("[0.0,1.6,0.0]", "[NaN,1.6,0.0]", 1)
    log("head_p_nan.nemolog", with_frame(1, nan_p), ":3:", "NaN")
    inf_p = dumps(frame(1 / 60)).replace("[0.0,1.6,0.0]", "[Infinity,1.6,0.0]", 1)
    log("head_p_infinity.nemolog", with_frame(1, inf_p), ":3:", "NaN and infinities")
    log("head_p_far.nemolog", with_frame(1, dumps(frame(1 / 60, head={"p": [1e6, 1.6, 0], "q": [0, 0, 0, 1]}))),
        ":3:", "head.p")
    log("head_p_two.nemolog", with_frame(1, dumps(frame(1 / 60, head={"p": [0, 1.6], "q": [0, 0, 0, 1]}))),
        ":3:", "head.p")
    log("head_q_zero.nemolog", with_frame(1, dumps(frame(1 / 60, head={"p": [0, 1.6, 0], "q": [0, 0, 0, 0]}))),
        ":3:", "head.q", "norm")
    log("head_q_far.nemolog", with_frame(1, dumps(frame(1 / 60, head={"p": [0, 1.6, 0], "q": [0, 0, 0, 2]}))),
        ":3:", "head.q", "norm")
    log("head_q_three.nemolog", with_frame(1, dumps(frame(1 / 60, head={"p": [0, 1.6, 0], "q": [0, 0, 1]}))),
        ":3:", "head.q")
    log("left_q_0_9.nemolog", with_frame(2, dumps(frame(2 / 60, left={"p": [0.2, 1, 0.2], "q": [0, 0, 0, 0.9]}))),
        ":4:", "left.q")
    f = frame(1 / 60); del f["head"]
    log("head_missing.nemolog", with_frame(1, dumps(f)), ":3:", "head")
    f = frame(1 / 60); f["lft"] = None
    log("unknown_field.nemolog", with_frame(1, dumps(f)), ":3:", "lft")
    gt = {"root": [0, 0.9, 0], "rotations": [[0, 0, 0, 1]] * 21}
    log("gt_21_rotations.nemolog", with_frame(1, dumps(frame(1 / 60, gt=gt))), ":3:", "gt.rotations")
    gt = {"root": [0, 0.9, 0], "rotations": [[0, 0, 0, 1]] * 21 + [[0, 0, 0, 3]]}
    log("gt_rotation_far.nemolog", with_frame(1, dumps(frame(1 / 60, gt=gt))), ":3:", "gt.rotations[21]")
    lines = good_lines()
    log("truncated_last_line.nemolog", lines[:-1] + [lines[-1][: len(lines[-1]) // 2]], ":5:", "truncated last line",
        end="")
    log("cut_middle_line.nemolog", with_frame(1, good_lines()[2][:40]), ":3:")
    log("deep_json.nemolog", with_frame(1, "[" * 10000 + "]" * 10000), ":3:")
    write("log", "latin1.nemolog", ("\n".join(good_lines()) + "\n").encode().replace(b"corpus", b"corp\xe9s"),
          ":1:", "UTF-8")
    # Timestamps a day apart: valid, but must resample in bounded memory (see bad_input.rs).


def lines():
    """UDP-style datagrams: one frame line cut short, as the only frame after a header."""
    full = dumps(frame(0.0, right={"p": [-0.2, 1.0, 0.2], "q": [0.0, 0.0, 0.0, 1.0]}))
    for name, cut in [("half", len(full) // 2), ("third", len(full) // 3), ("one_byte", 1),
                      ("all_but_brace", len(full) - 1), ("in_number", full.index("1.6") + 2)]:
        write("line", f"{name}.nemolog", dumps(HEADER) + "\n" + full[:cut] + "\n", ":2:")
    write("line", "two_in_one.nemolog", dumps(HEADER) + "\n" + full + full + "\n", ":2:")


BVH_OK = """HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
0 90 1 5 0 0 1 2 3
"""


def bvh(name, text, *expect):
    write("bvh", name, text, *expect)


def sub(line_no, new):
    lines = BVH_OK.split("\n")
    lines[line_no - 1] = new
    return "\n".join(lines)


def bvhs():
    bvh("empty.bvh", "", ":1:", "empty")
    bvh("no_hierarchy.bvh", BVH_OK.replace("HIERARCHY", "HIERARCHIE"), ":1:", "HIERARCHY")
    bvh("billion_frames.bvh", sub(17, "Frames: 1000000000"), ":17:", "hours")
    bvh("frames_negative.bvh", sub(17, "Frames: -2"), ":17:", "whole number")
    bvh("frames_text.bvh", sub(17, "Frames: many"), ":17:", "whole number")
    bvh("frame_time_zero.bvh", sub(18, "Frame Time: 0"), ":18:", "positive")
    bvh("frame_time_huge.bvh", sub(18, "Frame Time: 1e30"), ":18:", "outside")
    bvh("frame_time_nan.bvh", sub(18, "Frame Time: nan"), ":18:", "not finite")
    bvh("too_few_values.bvh", sub(20, "0 90 1 5 0 0 1 2"), ":20:", "frame 1", "8 values")
    bvh("too_many_values.bvh", sub(19, "0 90 0 0 0 0 0 0 0 0"), ":19:", "frame 0", "10 values")
    bvh("value_nan.bvh", sub(20, "0 90 1 5 NaN 0 1 2 3"), ":20:", "frame 1", "Xrotation of joint 'Hips'")
    bvh("value_inf.bvh", sub(20, "0 90 1 5 0 0 1 inf 3"), ":20:", "frame 1", "Xrotation of joint 'Spine'")
    bvh("value_text.bvh", sub(19, "0 90 0 zero 0 0 0 0 0"), ":19:", "frame 0", "Zrotation of joint 'Hips'")
    bvh("value_comma.bvh", sub(19, "0 90 0 0,5 0 0 0 0 0"), ":19:", "frame 0")
    bvh("channels_7.bvh", sub(5, "  CHANNELS 7 Xposition Yposition Zposition Zrotation Xrotation Yrotation Wrotation"),
        ":5:", "channel count")
    bvh("channel_name_bad.bvh", sub(9, "    CHANNELS 3 Zrotation Xrotation Qrotation"), ":9:", "channel name")
    bvh("channel_repeated.bvh", sub(9, "    CHANNELS 3 Zrotation Xrotation Zrotation"), ":9:", "repeated")
    bvh("offset_inf.bvh", sub(8, "    OFFSET 0 inf 0"), ":8:", "OFFSET of joint 'Spine'")
    bvh("offset_short.bvh", sub(8, "    OFFSET 0 10"), ":9:", "OFFSET of joint 'Spine' z")
    bvh("missing_brace.bvh", "\n".join(BVH_OK.split("\n")[:14]) + "\n", ":14:", "unexpected end of file")
    bvh("truncated_motion.bvh", "\n".join(BVH_OK.split("\n")[:19]) + "\n", ":19:", "truncated motion")
    bvh("extra_frames.bvh", BVH_OK + "0 90 1 5 0 0 1 2 3\n", ":21:", "more motion lines")
    bvh("two_roots.bvh", BVH_OK.replace("MOTION", "ROOT Other\n{\n  OFFSET 0 0 0\n  CHANNELS 0\n}\nMOTION"), ":16:",
        "only one ROOT")
    deep = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n" + "JOINT j\n{\nOFFSET 0 1 0\nCHANNELS 0\n" * 200
    deep += "}\n" * 201 + "MOTION\nFrames: 0\nFrame Time: 0.01\n"
    bvh("deep_nesting.bvh", deep, ":258:", "nested more than")
    write("bvh", "binary.bvh", b"\x00\xff\xfe BVH?", ":1:", "UTF-8")


# Pickles, hand-assembled (protocol 2, the opcodes torch.save writes).

def u32(n):
    return struct.pack("<I", n)


def s(text):
    b = text.encode()
    return b"X" + u32(len(b)) + b


def glob(module, name):
    return b"c" + module.encode() + b"\n" + name.encode() + b"\n"


def tensor(key, size, stride, offset=0, storage="FloatStorage", numel=None):
    ints = lambda xs: b"(" + b"".join(b"J" + struct.pack("<i", x) for x in xs) + b"t"
    numel = numel if numel is not None else max(1, eval("*".join(map(str, size)) or "1"))
    return (glob("torch._utils", "_rebuild_tensor_v2") + b"(" + b"(" + s("storage") + glob("torch", storage)
            + s(key) + s("cpu") + b"J" + struct.pack("<i", min(numel, 2**31 - 1)) + b"tQ"
            + b"J" + struct.pack("<i", offset) + ints(size) + ints(stride) + b"\x89"
            + glob("collections", "OrderedDict") + b")Rt" + b"R")


def state_dict(entries):
    body = b"\x80\x02" + glob("collections", "OrderedDict") + b")R("
    for name, t in entries:
        body += s(name) + t
    return body + b"u."


def torch_zip(pickle, storages=None, byteorder=b"little", name="archive"):
    buf = io.BytesIO()
    # A fixed timestamp keeps regenerated files byte-identical.
    entry = lambda path: zipfile.ZipInfo(path, date_time=(2026, 1, 1, 0, 0, 0))
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        z.writestr(entry(f"{name}/data.pkl"), pickle)
        if byteorder is not None:
            z.writestr(entry(f"{name}/byteorder"), byteorder)
        for key, data in (storages or {}).items():
            z.writestr(entry(f"{name}/data/{key}"), data)
        z.writestr(entry(f"{name}/version"), "3\n")
    return buf.getvalue()


def pt(name, data, *expect):
    write("checkpoint", name, data, *expect)


def safetensors(header, data=b""):
    h = json.dumps(header).encode()
    return struct.pack("<Q", len(h)) + h + data


def checkpoints():
    small = struct.pack("<4f", 1, 2, 3, 4)
    good = state_dict([("w", tensor("0", [2, 2], [2, 1]))])
    pt("empty.pt", b"", "safetensors")
    pt("random_bytes.pt", bytes(range(256)) * 4, "safetensors")
    pt("zip_no_pkl.pt", torch_zip(b"").replace(b"data.pkl", b"data.pkx"), "no data.pkl")
    pt("truncated_zip.pt", torch_zip(good, {"0": small})[:150], "zip")
    pt("os_system.pt", torch_zip(b"\x80\x02" + glob("os", "system") + s("echo pwned") + b"\x85R."),
       "data.pkl at byte", "refusing global 'os.system'")
    pt("builtins_eval.pt", torch_zip(b"\x80\x02" + glob("builtins", "eval") + s("1+1") + b"\x85R."),
       "refusing global 'builtins.eval'")
    pt("subprocess_popen_stack_global.pt",
       torch_zip(b"\x80\x04" + b"\x8c\x0asubprocess\x8c\x05Popen\x93" + s("ls") + b"\x85R."),
       "refusing global 'subprocess.Popen'")
    pt("torch_load_global.pt", torch_zip(b"\x80\x02" + glob("torch", "load") + s("x.pt") + b"\x85R."),
       "refusing global 'torch.load'")
    pt("nn_module.pt", torch_zip(b"\x80\x02" + glob("torch.nn.modules.linear", "Linear") + b")\x81."),
       "refusing global 'torch.nn.modules.linear.Linear'")
    pt("deep_tuples.pt", torch_zip(b"\x80\x02)" + b"\x85" * 100000 + b"."), "data.pkl at byte 35", "nested")
    laughs = b"\x80\x02]q\x00" + b"".join(b"](h" + bytes([i]) + b"h" + bytes([i]) + b"eq" + bytes([i + 1])
                                          for i in range(64)) + b"."
    pt("billion_laughs.pt", torch_zip(laughs), "data.pkl at byte", "nested more than 32")
    pt("unsupported_opcode_inst.pt", torch_zip(b"\x80\x02iposix\nsystem\n."), "unsupported pickle opcode")
    pt("truncated_pickle.pt", torch_zip(good[: len(good) // 2]), "data.pkl at byte", "truncated")
    pt("not_a_dict.pt", torch_zip(b"\x80\x02]."), "not a dict")
    pt("huge_shape.pt", torch_zip(state_dict([("w", tensor("0", [1 << 30, 1 << 30, 1 << 30], [0, 0, 1]))]),
                                  {"0": small}), "tensor 'w'")
    pt("tensor_of_33_dims.pt", torch_zip(state_dict([("w", tensor("0", [1] * 33, [1] * 33))]), {"0": small}),
       "data.pkl at byte", "a tensor of 33 dimensions")
    zeros = struct.pack("<4096f", *[0.0] * 4096)
    pt("storage_aliased_300_times.pt",
       torch_zip(state_dict([(f"w{i:03}", tensor("0", [4096], [1])) for i in range(300)]), {"0": zeros}),
       "tensor 'w0", "more than 4×")
    pt("shape_past_storage.pt", torch_zip(state_dict([("w", tensor("0", [1000, 1000], [1000, 1]))]), {"0": small}),
       "tensor 'w'", "holds 16 bytes")
    pt("non_contiguous.pt", torch_zip(state_dict([("w", tensor("0", [2, 2], [1, 2]))]), {"0": small}),
       "tensor 'w'", "contiguous")
    pt("negative_offset.pt", torch_zip(state_dict([("w", tensor("0", [2], [1], offset=-1))]), {"0": small}),
       "negative storage offset")
    pt("big_endian.pt", torch_zip(good, {"0": small}, byteorder=b"big"), "byte order 'big'")
    pt("long_storage.pt", torch_zip(state_dict([("w", tensor("0", [2], [1], storage="LongStorage"))]),
                                    {"0": small}), "tensor 'w'", "dtype")
    pt("storage_missing.pt", torch_zip(good, {}), "entry 'archive/data/0'")
    pt("wrong_tensor_names.pt", torch_zip(good, {"0": small}), "w")
    # safetensors
    pt("st_header_len_huge.safetensors", struct.pack("<Q", 1 << 62) + b"{}", "safetensors")
    pt("st_header_past_file.safetensors", struct.pack("<Q", 1000) + b'{"a":1}', "safetensors")
    pt("st_header_not_json.safetensors", struct.pack("<Q", 8) + b"not json", "safetensors")
    pt("st_shape_huge.safetensors",
       safetensors({"w": {"dtype": "F32", "shape": [1 << 40, 1 << 40], "data_offsets": [0, 16]}}, small),
       "safetensors")
    pt("st_offsets_past_data.safetensors",
       safetensors({"w": {"dtype": "F32", "shape": [4], "data_offsets": [0, 1600]}}, small), "safetensors")
    pt("st_dtype_i64.safetensors",
       safetensors({"w": {"dtype": "I64", "shape": [2], "data_offsets": [0, 16]}}, small), "tensor 'w'", "dtype")
    pt("st_truncated.safetensors",
       safetensors({"w": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]}}, small)[:-3], "safetensors")
    pt("st_wrong_shape_for_model.safetensors",
       safetensors({"w": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]}}, small), "w")
    # Weights that are not finite (or beyond bf16's range): refused at load with the tensor, the
    # element's index and its value, whatever the dtype; a one-tensor file is enough, as the
    # check runs before the names are matched against the architecture.
    nan = struct.pack("<4f", 1, 2, float("nan"), 4)
    pt("nan_weight.pt", torch_zip(state_dict([("decoder.0.weight", tensor("0", [2, 2], [2, 1]))]), {"0": nan}),
       "tensor 'decoder.0.weight'", "element [1, 0]", "is NaN")
    inf = struct.pack("<4f", 1, float("-inf"), 3, 4)
    pt("inf_weight.pt", torch_zip(state_dict([("decoder.0.weight", tensor("0", [2, 2], [2, 1]))]), {"0": inf}),
       "tensor 'decoder.0.weight'", "element [0, 1]", "is -inf")
    bf16_inf = struct.pack("<4H", 0x3F80, 0x3F80, 0x3F80, 0x7F80)
    pt("bf16_inf_weight.pt",
       torch_zip(state_dict([("gru.0.weight_hh", tensor("0", [4], [1], storage="BFloat16Storage"))]), {"0": bf16_inf}),
       "tensor 'gru.0.weight_hh'", "element [3]", "is inf")
    pt("st_nan_weight.safetensors",
       safetensors({"decoder.0.weight": {"dtype": "F32", "shape": [2, 2], "data_offsets": [0, 16]}}, nan),
       "tensor 'decoder.0.weight'", "element [1, 0]", "is NaN")
    f16_nan = struct.pack("<4H", 0x3C00, 0x7E00, 0x3C00, 0x3C00)
    pt("st_f16_nan_weight.safetensors",
       safetensors({"tamt.0.initial_token": {"dtype": "F16", "shape": [4], "data_offsets": [0, 8]}}, f16_nan),
       "tensor 'tamt.0.initial_token'", "element [1]", "is NaN")
    pt("st_bf16_inf_weight.safetensors",
       safetensors({"embed.0.rot.weight": {"dtype": "BF16", "shape": [2, 2], "data_offsets": [0, 8]}}, bf16_inf),
       "tensor 'embed.0.rot.weight'", "element [1, 1]", "is inf")
    huge = struct.pack("<4f", 1, 2, 3, 3.4e38)
    pt("st_beyond_bf16_weight.safetensors",
       safetensors({"decoder.2.bias": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]}}, huge),
       "tensor 'decoder.2.bias'", "element [3]", "bfloat16")


# Good files: what real writers produce; every one must be accepted.

def good():
    # A log as Windows tools and a 3-decimal recorder write it: BOM, CRLF, blank lines,
    # quaternions off unit by rounding.
    lines = [dumps(HEADER)]
    for k in range(120):
        c, s_ = 0.995, 0.0998  # cos/sin of a small yaw, rounded: norm 0.99999
        lines.append(dumps({"t": round(k / 72, 4), "head": {"p": [0.01, 1.62, 0.03], "q": [0.0, round(s_, 3), 0.0, round(c, 3)]},
                            "left": None if k % 7 == 0 else {"p": [0.2, 1.05, 0.18], "q": [0.1, 0.2, 0.3, 0.927]},
                            "right": {"p": [-0.21, 1.05, 0.18], "q": [0.104, 0.197, 0.305, 0.925]}}))
    write("good", "windows_3_decimals.nemolog", ("\ufeff" + "\r\n".join(lines) + "\r\n\r\n\r\n").encode("utf-8"))
    frames = 3
    def motion(channels_per_joint, frames=frames):
        return "\n".join(" ".join("0.000000" for _ in range(channels_per_joint)) for _ in range(frames))
    # Blender (io_anim_bvh): tabs, CHANNELS 6 on the root, 3 elsewhere, "Frame Time: 0.041667".
    blender = ("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.000000 0.000000 0.000000\n\tCHANNELS 6 Xposition Yposition Zposition "
               "Xrotation Yrotation Zrotation\n\tJOINT Spine\n\t{\n\t\tOFFSET 0.000000 0.100000 0.000000\n\t\tCHANNELS 3 "
               "Xrotation Yrotation Zrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0.000000 0.200000 0.000000\n\t\t}\n\t}\n}\n"
               "MOTION\nFrames: 3\nFrame Time: 0.041667\n" + motion(9) + "\n")
    write("good", "blender.bvh", blender)
    # MotionBuilder: namespaced names, ZXY order, 30 fps, trailing spaces, CRLF.
    mobu = ("HIERARCHY\r\nROOT Character1_Hips\r\n{\r\n    OFFSET 0.00 97.00 0.00\r\n    CHANNELS 6 Xposition Yposition "
            "Zposition Zrotation Xrotation Yrotation \r\n    JOINT Character1_Spine\r\n    {\r\n        OFFSET 0.00 9.50 "
            "0.00\r\n        CHANNELS 3 Zrotation Xrotation Yrotation \r\n        End Site \r\n        {\r\n            "
            "OFFSET 0.00 10.00 0.00\r\n        }\r\n    }\r\n}\r\nMOTION\r\nFrames: 3\r\nFrame Time: 0.033333\r\n"
            + motion(9).replace("\n", " \r\n") + " \r\n")
    write("good", "motionbuilder.bvh", mobu)
    # Rokoko: every joint with 6 channels (positions repeat the OFFSET), YXZ order, 100 fps.
    rokoko = ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation "
              "Zrotation\n  JOINT Spine\n  {\n    OFFSET 0 10 0\n    CHANNELS 6 Xposition Yposition Zposition Yrotation "
              "Xrotation Zrotation\n    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\nMOTION\nFrames: 3\n"
              "Frame Time: 0.01\n" + "\n".join("0 95 0 0 0 0 0 10 0 1 2 3" for _ in range(3)) + "\n")
    write("good", "rokoko.bvh", rokoko)
    # Xsens MVN: tabs, BOM, 60 fps, lower-case "End site", blank line before MOTION.
    xsens = ("\ufeffHIERARCHY\nROOT Pelvis\n{\n\tOFFSET 0.000000 0.000000 0.000000\n\tCHANNELS 6 Xposition Yposition "
             "Zposition Zrotation Xrotation Yrotation\n\tJOINT L5\n\t{\n\t\tOFFSET 0.000000 10.000000 0.000000\n\t\t"
             "CHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd site\n\t\t{\n\t\t\tOFFSET 0.000000 10.000000 "
             "0.000000\n\t\t}\n\t}\n}\n\nMOTION\nFrames:\t3\nFrame Time:\t0.016667\n" + motion(9).replace(" ", "\t") + "\n\n")
    write("good", "xsens.bvh", xsens.encode("utf-8"))


def main():
    logs()
    lines()
    bvhs()
    checkpoints()
    gltfs(write)
    good()
    (ROOT / "expected.json").write_text(json.dumps(dict(sorted(EXPECTED.items())), indent=1) + "\n")
    counts = {}
    for k in EXPECTED:
        counts[k.split("/")[0]] = counts.get(k.split("/")[0], 0) + 1
    print(f"{len(EXPECTED)} bad files {counts}, good samples: {len(list((ROOT / 'good').iterdir()))}")


if __name__ == "__main__":
    main()
