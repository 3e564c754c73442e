#!/usr/bin/env python3
"""Seed corpora for the fuzz targets, from the committed bad-input corpus, the demo logs and
the shipped checkpoint (nothing from ../shared): fuzz/corpus/<target>/. Run by scripts/fuzz.sh."""
import io
import math
import struct
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BAD = ROOT / "tests" / "bad-input"
OUT = ROOT / "fuzz" / "corpus"


def put(target, name, data):
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def main():
    for f in sorted((BAD / "checkpoint").iterdir()):
        put("checkpoint", f.name, f.read_bytes())
        if f.suffix == ".safetensors":
            put("safetensors", f.name, f.read_bytes())
        elif f.read_bytes().startswith(b"PK\x03\x04"):
            try:
                with zipfile.ZipFile(io.BytesIO(f.read_bytes())) as z:
                    for n in z.namelist():
                        if n.endswith("data.pkl"):
                            put("pickle", f.stem + ".pkl", z.read(n))
            except zipfile.BadZipFile:
                pass
    with zipfile.ZipFile(ROOT / "weights" / "nemo.pt") as z:
        pkl = next(n for n in z.namelist() if n.endswith("data.pkl"))
        put("pickle", "nemo.pkl", z.read(pkl))
    for f in sorted((BAD / "bvh").iterdir()) + sorted((BAD / "good").glob("*.bvh")):
        put("bvh", f.name, f.read_bytes())
    for f in sorted((BAD / "log").iterdir()) + sorted((BAD / "line").iterdir()) + sorted((BAD / "good").glob("*.nemolog")):
        put("nemolog", f.parent.name + "_" + f.name, f.read_bytes())
    for demo in sorted((ROOT / "demo").glob("*.nemolog")):
        lines = demo.read_bytes().split(b"\n")
        put("nemolog", demo.stem + "_head.nemolog", b"\n".join(lines[:30]) + b"\n")
        for k in (1, 2, 100, 500):
            put("nemolog_line", f"{demo.stem}_{k}.txt", lines[k])
        # UDP: datagrams in order, then a burst out of order and one cut in half.
        put("udp_stream", demo.stem + "_in_order.txt", b"\n".join(lines[1:20]))
        put("udp_stream", demo.stem + "_burst.txt", b"\n".join(lines[1:5] + lines[10:6:-1] + [lines[11][:90]]))
    for f in sorted((BAD / "line").iterdir()):
        put("nemolog_line", f.name, f.read_bytes().split(b"\n")[1])
    # Avatars: the broken glTF corpus and the good humanoid it is made from.
    for f in sorted((BAD / "gltf").iterdir()) + [BAD / "good" / "humanoid.glb"]:
        put("gltf_avatar", f.name, f.read_bytes())
    # The session: records of 24 f32 (t, head p+q, left p+q, right p+q, two tracked flags).
    for name, frames in [("standing", 30), ("short", 3)]:
        data = b""
        for k in range(frames):
            t = k / 60
            yaw = 0.3 * math.sin(t)
            q = [0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2)]
            rec = [t, 0.0, 1.62, 0.0, *q, 0.25, 1.1, 0.3, 0, 0, 0, 1, -0.25, 1.1, 0.3, 0, 0, 0, 1, 1.0, 1.0 if k % 2 else -1.0]
            data += struct.pack("<24f", *rec)
        put("session", name, data)
    print("seeds in", OUT, {d.name: len(list(d.iterdir())) for d in sorted(OUT.iterdir())}, file=sys.stderr)


if __name__ == "__main__":
    main()
