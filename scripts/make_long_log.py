#!/usr/bin/env python3
"""A long tracking log for export and memory measurements: a log's frames repeated, back to
back, to MINUTES of motion, ground truth dropped (standard library only).

    python3 scripts/make_long_log.py demo/walk-ht.nemolog 60 .cache/one-hour.nemolog
"""
import json
import sys

src, minutes, out = sys.argv[1], float(sys.argv[2]), sys.argv[3]
lines = open(src).read().splitlines()
header, frames = json.loads(lines[0]), [json.loads(l) for l in lines[1:] if l.strip()]
period = frames[-1]["t"] - frames[0]["t"] + 1 / 60
header["source"] = f"{src} repeated to {minutes:g} min"
with open(out, "w") as f:
    f.write(json.dumps(header, separators=(",", ":")) + "\n")
    k = 0
    while k * period < minutes * 60:
        for fr in frames:
            fr = dict(fr)
            fr.pop("gt", None)
            fr["t"] = round(fr["t"] + k * period, 6)
            f.write(json.dumps(fr, separators=(",", ":")) + "\n")
        k += 1
print(f"{out}: {k} repeats, {k * len(frames)} frames")
