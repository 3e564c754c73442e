"""Records a reader can follow (issue 24): weights, training runs and benchmark or fuzzing
campaigns are named by version (nemo-vN), date and commit, never by the number of the work
session that produced them, which means nothing outside the team.

Every tracked text file is scanned, and every tracked path. "Session" alone is an API word
here (`Session`, `RefinedSession`, `SessionBatch`, "a session's signal side"), so only a
number right after it counts, as does a run suffix like `-s<N>-` in a name. The patterns are
built from pieces so that this file does not match them itself.
"""

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Formats that are binary whatever their bytes say; anything else with a NUL byte is skipped too.
BINARY_SUFFIXES = {".pt", ".safetensors", ".png", ".apng", ".glb", ".nemolog", ".jpg", ".gif", ".zip", ".pkl", ".bin"}

_WORD = "sess" + "ion"
COUNTER = re.compile(
    "|".join(
        [
            r"\b" + _WORD + r"s?[ _-]?[0-9]",  # the label: "<word> 3", "<word>s 4-6", "<word>-5", "<word>6.sh"
            r"-" + "s" + r"[0-9]+-",  # a run suffix in a file name: "nemo-" + "s6-log.csv"
        ]
    ),
    re.IGNORECASE,
)


def tracked_files() -> list[str]:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not in a git checkout")
    return [p for p in out.stdout.decode("utf-8", "replace").split("\0") if p]


def counter_labels(text: str, name: str) -> list[str]:
    return [f"{name}:{n}: {line.strip()[:160]}" for n, line in enumerate(text.splitlines(), 1) if COUNTER.search(line)]


def test_the_pattern_catches_counters_and_spares_the_api_word():
    w, W = _WORD, _WORD.capitalize()
    for bad in [f"{W} 3: 1,000 more steps", f"the shipped weights ({w} 6)", f"{w}s 4–6's runs",
                f"the {w}-5 weights", f"training/{w}5.sh", "nemo-" + "s6-log.csv", f"Until {w} 6 ..."]:
        assert COUNTER.search(bad), bad
    for good in [f"{W}::new", f"Refined{W}", f"{W}Batch", f"a {w}'s signal side", f"{w} tests",
                 f"`{w}` 75.43 M", "nemo-v4-log.csv", "runs/v3-nemo.pt", "x86_64-unknown-linux-gnu"]:
        assert not COUNTER.search(good), good


def test_no_file_or_path_names_a_run_by_a_session_counter():
    found = []
    for path in tracked_files():
        found += counter_labels(path, "(path)")
        full = ROOT / path
        if full.suffix.lower() in BINARY_SUFFIXES or not full.is_file() or full.is_symlink():
            continue
        data = full.read_bytes()
        if b"\0" in data:
            continue
        found += counter_labels(data.decode("utf-8", "replace"), path)
    assert not found, (
        "name runs by version and date (nemo-vN, 2026-12-16, commit), not by a work-session "
        "number:\n" + "\n".join(found)
    )
