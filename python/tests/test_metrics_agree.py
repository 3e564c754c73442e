"""nemo_torch.metrics_agree: the release's check that the Python and Rust evaluations agree."""

import json
import subprocess
import sys

import pytest

from nemo_torch.metrics import KEYS
from nemo_torch.metrics_agree import REL_TOL, disagreements


def metrics(**changes):
    m = {key: 1.0 + k for k, key in enumerate(KEYS)}
    m.update(frames=91424, clips=324)
    m.update(changes)
    return m


def test_means_a_few_parts_in_a_million_apart_agree():
    rust = metrics(jitter_1e2_m_s3=metrics()["jitter_1e2_m_s3"] * (1 + 2e-6))
    assert disagreements(metrics(), rust) == []


def test_a_metric_that_parts_is_named_with_both_values():
    mpjpe = metrics()["mpjpe_cm"]
    bad = disagreements(metrics(), metrics(mpjpe_cm=mpjpe * (1 + 10 * REL_TOL)))
    assert len(bad) == 1 and bad[0].startswith("mpjpe_cm: ") and "(Python)" in bad[0] and "(Rust)" in bad[0]


def test_other_frame_counts_or_a_missing_key_disagree():
    rust = metrics(frames=91423)
    del rust["hh_mpjpe_cm"]
    bad = disagreements(metrics(), rust)
    assert [line.split(":")[0] for line in bad] == ["frames", "hh_mpjpe_cm"]


def test_the_command_fails_naming_both_files(tmp_path):
    py, rs = tmp_path / "nemo-ht.json", tmp_path / "ht-none.json"
    py.write_text(json.dumps(metrics()))
    rs.write_text(json.dumps(metrics(clips=323)))
    run = subprocess.run([sys.executable, "-m", "nemo_torch.metrics_agree", str(py), str(rs)],
                         capture_output=True, text=True)
    assert run.returncode == 1
    assert f"{py} and {rs} disagree" in run.stderr and "clips: 324 (Python) vs 323 (Rust)" in run.stderr
    rs.write_text(json.dumps(metrics()))
    assert subprocess.run([sys.executable, "-m", "nemo_torch.metrics_agree", str(py), str(rs)]).returncode == 0


@pytest.mark.parametrize("text", ["", "{not json", "[1, 2]"])
def test_an_unreadable_file_names_itself(tmp_path, text):
    bad = tmp_path / "ht-none.json"
    bad.write_text(text)
    good = tmp_path / "nemo-ht.json"
    good.write_text(json.dumps(metrics()))
    run = subprocess.run([sys.executable, "-m", "nemo_torch.metrics_agree", str(good), str(bad)],
                         capture_output=True, text=True)
    assert run.returncode == 1 and str(bad) in run.stderr
