"""`nemo live` against a real OSC implementation (issue 20): python-osc's UDP server on
loopback receives the bridge's stream of the demo log. Every message must parse, carry one of
VRChat's tracker addresses with three floats, and each tracker — converted back from Unity's
frame and Euler order to OpenXR's — must equal the joint nemo recorded for it within 1 mm and
0.1 degrees. `nemo live --record` writes what each bundle carried; docs/vrchat.md.
"""

import json
import socket
import subprocess
import threading
from pathlib import Path

import numpy as np
from pythonosc.dispatcher import Dispatcher
from pythonosc.osc_server import BlockingOSCUDPServer

ROOT = Path(__file__).resolve().parents[2]
NEMO = ROOT / "target" / "release" / "nemo"
VRCHAT = {f"/tracking/trackers/{n}/{k}" for n in [*map(str, range(1, 9)), "head"] for k in ("position", "rotation")}


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def axis_quat(axis, deg):
    h = np.radians(deg) / 2
    q = np.zeros(4)
    q["xyz".index(axis)] = np.sin(h)
    q[3] = np.cos(h)
    return q


def openxr_from_unity(position, euler_deg, scale):
    """What a receiver does to get OpenXR's pose back: Unity's Quaternion.Euler(x, y, z) is
    Ry * Rx * Rz; Unity -> OpenXR flips Z: p -> (x, y, -z), q -> (-x, -y, z, w)."""
    x, y, z = euler_deg
    u = quat_mul(quat_mul(axis_quat("y", y), axis_quat("x", x)), axis_quat("z", z))
    q = np.array([-u[0], -u[1], u[2], u[3]])
    p = np.array([position[0], position[1], -position[2]]) / scale
    return p, q


def angle_deg(a, b):
    d = abs(float(np.dot(a / np.linalg.norm(a), b / np.linalg.norm(b))))
    return float(np.degrees(2 * np.arccos(min(1.0, d))))


def test_python_osc_receives_vrchat_trackers_that_convert_back_to_nemos_joints(tmp_path):
    assert NEMO.exists(), f"{NEMO} missing: run scripts/setup.sh"
    received = []
    lock = threading.Lock()

    def handler(address, *args):
        with lock:
            received.append((address, args))

    dispatcher = Dispatcher()
    dispatcher.set_default_handler(handler)
    # One datagram (one bundle, one frame) at a time, in arrival order: the threading server
    # hands each datagram to its own thread, so two frames' messages could interleave in
    # `received` and the 18-message slices below would mix frames (seen once in CI).
    server = BlockingOSCUDPServer(("127.0.0.1", 0), dispatcher)
    # Loopback UDP loses a datagram only when the receive buffer overflows, and on a loaded
    # machine this handler can fall far behind nemo's 8x-speed replay (seen once in CI: 2 of
    # 1,224 bundles dropped while two builds ran). A buffer that holds the whole replay (1,224
    # datagrams of about 1 KB) takes the machine's load out of the test; nemo sends every frame.
    try:  # SO_RCVBUFFORCE (Linux's 33; Python's socket module does not name it) needs root
        server.socket.setsockopt(socket.SOL_SOCKET, getattr(socket, "SO_RCVBUFFORCE", 33), 32 << 20)
    except OSError:  # capped by net.core.rmem_max
        server.socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 32 << 20)
    port = server.server_address[1]
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    record = tmp_path / "sent.jsonl"
    try:
        run = subprocess.run(
            [str(NEMO), "live", "--weights", str(ROOT / "weights/nemo.pt"), "--log", str(ROOT / "demo/walk-ht.nemolog"),
             "--realtime", "--speed", "8", "--osc", f"127.0.0.1:{port}", "--trackers", "hip,chest,feet,knees,elbows",
             "--record", str(record)],
            capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        # Loopback delivers what was sent; give the server's threads a moment to finish.
        import time
        time.sleep(0.5)
    finally:
        server.shutdown()
        server.server_close()
    sent = [json.loads(line) for line in record.read_text().splitlines()]
    with lock:
        messages = list(received)
    assert {a for a, _ in messages} <= VRCHAT, sorted({a for a, _ in messages} - VRCHAT)
    assert all(len(args) == 3 and all(isinstance(v, float) for v in args) for _, args in messages)
    # One bundle per 60 Hz frame: 8 trackers x 2 + the head's 2 messages.
    frames = [messages[i:i + 18] for i in range(0, len(messages), 18)]
    assert len(messages) == 18 * len(sent), f"{len(messages)} messages for {len(sent)} frames"
    worst_mm, worst_deg = 0.0, 0.0
    for frame, truth in zip(frames, sent):
        got = dict(frame)
        for number, want in truth["trackers"].items():
            p, q = openxr_from_unity(got[f"/tracking/trackers/{number}/position"],
                                     got[f"/tracking/trackers/{number}/rotation"], truth["scale"])
            worst_mm = max(worst_mm, 1000 * float(np.linalg.norm(p - np.array(want["p"]))))
            worst_deg = max(worst_deg, angle_deg(q, np.array(want["q"])))
        p, q = openxr_from_unity(got["/tracking/trackers/head/position"], got["/tracking/trackers/head/rotation"], truth["scale"])
        worst_mm = max(worst_mm, 1000 * float(np.linalg.norm(p - np.array(truth["head"]["p"]))))
        worst_deg = max(worst_deg, angle_deg(q, np.array(truth["head"]["q"])))
    print(f"python-osc: {len(messages)} messages in {len(frames)} bundles from nemo live; "
          f"worst tracker {worst_mm:.6f} mm, {worst_deg:.6f} deg off nemo's joints")
    assert worst_mm <= 1.0 and worst_deg <= 0.1, (worst_mm, worst_deg)
