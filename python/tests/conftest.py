import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))


@pytest.fixture(scope="session")
def small_prepared(tmp_path_factory) -> str:
    """A few real test clips prepared by the release `nemo` binary (built by scripts/setup.sh)."""
    data = Path(os.environ.get("NEMO_DATA", ROOT / ".cache" / "motion"))
    nemo = ROOT / "target" / "release" / "nemo"
    assert (data / "splits.json").exists(), f"no motion data at {data}: run scripts/setup.sh"
    assert nemo.exists(), f"{nemo} missing: run scripts/setup.sh"
    out = tmp_path_factory.mktemp("prepared") / "small.safetensors"
    subprocess.run([str(nemo), "prepare", "--data", str(data), "--split", "test", "--limit", "6", "--out", str(out)], check=True, capture_output=True)
    return str(out)
