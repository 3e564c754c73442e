"""nemo's C ABI through Python's ctypes (issue 18): the demo logs replayed through
libnemo_capi.so must give `nemo run --digest`'s recorded digests bit for bit (network alone and
with the fit), and bad calls must come back as status codes with messages, never a crash.
The structs below are transcribed from crates/nemo-capi/include/nemo.h."""

import ctypes
import json
import struct
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LIB = ROOT / "target" / "release" / "libnemo_capi.so"
FRAMES = ROOT / "target" / "release" / "examples" / "replay_frames"


class Pose(ctypes.Structure):
    _fields_ = [("position", ctypes.c_float * 3), ("rotation", ctypes.c_float * 4)]


class Frame(ctypes.Structure):
    _fields_ = [("head", Pose), ("left_hand", Pose), ("right_hand", Pose),
                ("left_tracked", ctypes.c_uint8), ("right_tracked", ctypes.c_uint8)]


class Body(ctypes.Structure):
    _fields_ = [("joints", (ctypes.c_float * 3) * 22), ("local_rotations", (ctypes.c_float * 4) * 22),
                ("root", ctypes.c_float * 3), ("hand_forecasts", Pose * 2)]


OK, NULL_POINTER, WRONG_SIZE, LOAD, SETTING = 0, 1, 2, 3, 4


@pytest.fixture(scope="module")
def nemo():
    assert LIB.exists(), f"{LIB} missing: run scripts/setup.sh"
    lib = ctypes.CDLL(str(LIB))
    lib.nemo_model_load.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p)]
    lib.nemo_session_new.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.POINTER(ctypes.c_void_p)]
    lib.nemo_session_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(Frame), ctypes.c_size_t,
                                      ctypes.POINTER(Body), ctypes.c_size_t]
    lib.nemo_session_set_user_height.argtypes = [ctypes.c_void_p, ctypes.c_float]
    lib.nemo_last_error.argtypes = [ctypes.c_char_p, ctypes.c_size_t]
    lib.nemo_last_error.restype = ctypes.c_size_t
    lib.nemo_model_free.argtypes = [ctypes.c_void_p]
    lib.nemo_session_free.argtypes = [ctypes.c_void_p]
    return lib


def last_error(lib) -> str:
    buf = ctypes.create_string_buffer(1024)
    lib.nemo_last_error(buf, len(buf))
    return buf.value.decode()


def fnv(digest: int, values) -> int:
    for v in values:
        for b in struct.pack("<f", v):
            digest = ((digest ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return digest


def replay(lib, frames_txt: Path, fit: int) -> str:
    model = ctypes.c_void_p()
    assert lib.nemo_model_load(str(ROOT / "weights/nemo.pt").encode(), ctypes.byref(model)) == OK, last_error(lib)
    session = ctypes.c_void_p()
    assert lib.nemo_session_new(model, fit, ctypes.byref(session)) == OK
    lib.nemo_model_free(model)  # the session keeps the weights
    frame, body, digest = Frame(), Body(), 0xCBF29CE484222325
    for line in frames_txt.read_text().splitlines():
        v = line.split()
        t, nums = float(v[0]), [float(x) for x in v[1:22]]
        for k, pose in enumerate((frame.head, frame.left_hand, frame.right_hand)):
            pose.position[:] = nums[7 * k:7 * k + 3]
            pose.rotation[:] = nums[7 * k + 3:7 * k + 7]
        frame.left_tracked, frame.right_tracked = int(v[22]), int(v[23])
        status = lib.nemo_session_step(session, t, ctypes.byref(frame), ctypes.sizeof(Frame), ctypes.byref(body),
                                       ctypes.sizeof(Body))
        assert status == OK, last_error(lib)
        digest = fnv(digest, [c for q in body.local_rotations for c in q])
        digest = fnv(digest, list(body.root))
        digest = fnv(digest, [c for p in body.joints for c in p])
    lib.nemo_session_free(session)
    return f"{digest:016x}"


@pytest.mark.parametrize("log", ["walk-ht.nemolog", "walk-mc.nemolog"])
def test_ctypes_replays_the_demo_logs_to_nemo_runs_digests(nemo, log, tmp_path):
    assert FRAMES.exists(), f"{FRAMES} missing: run scripts/setup.sh"
    frames = tmp_path / "frames.txt"
    subprocess.run([str(FRAMES), str(ROOT / "demo" / log), str(frames)], check=True)
    golden = json.loads((ROOT / "tests/golden/digests.json").read_text())["fnv1a64"]
    assert replay(nemo, frames, 0) == golden[f"{log} f32"]
    assert replay(nemo, frames, 3) == golden[f"{log} fit-auto"]


def test_bad_calls_are_status_codes_with_messages(nemo):
    model = ctypes.c_void_p()
    assert nemo.nemo_model_load(b"/no/such/weights.pt", ctypes.byref(model)) == LOAD
    assert "/no/such/weights.pt" in last_error(nemo)
    assert nemo.nemo_model_load(None, ctypes.byref(model)) == NULL_POINTER
    assert nemo.nemo_model_load(str(ROOT / "weights/nemo.pt").encode(), ctypes.byref(model)) == OK
    session = ctypes.c_void_p()
    assert nemo.nemo_session_new(model, 7, ctypes.byref(session)) == SETTING
    assert nemo.nemo_session_new(model, 0, ctypes.byref(session)) == OK
    assert nemo.nemo_session_set_user_height(session, 9.0) == SETTING
    assert "height" in last_error(nemo)
    frame, body = Frame(), Body()
    assert nemo.nemo_session_step(session, 0.0, ctypes.byref(frame), ctypes.sizeof(Frame) - 1, ctypes.byref(body),
                                  ctypes.sizeof(Body)) == WRONG_SIZE
    assert nemo.nemo_session_step(None, 0.0, ctypes.byref(frame), ctypes.sizeof(Frame), ctypes.byref(body),
                                  ctypes.sizeof(Body)) == NULL_POINTER
    # A zero quaternion head is bad data, not a bad call: the fault policy holds a standing body.
    frame.head.rotation[:] = [0, 0, 0, 0]
    assert nemo.nemo_session_step(session, 0.0, ctypes.byref(frame), ctypes.sizeof(Frame), ctypes.byref(body),
                                  ctypes.sizeof(Body)) == OK
    assert all(abs(c) < 100 for p in body.joints for c in p)
    nemo.nemo_session_free(session)
    nemo.nemo_model_free(model)
