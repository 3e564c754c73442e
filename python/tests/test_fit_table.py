"""nemo_torch.fit_table: the BENCHMARKS fit-effect table from `nemo eval --json` files."""

import json
import re
from pathlib import Path

import pytest

from nemo_torch.fit_table import ROWS, table

METRICS = {"hh_mpjpe_cm": 9.564, "mpjpe_cm": 4.23546, "upper_mpjpe_cm": 4.409, "lower_mpjpe_cm": 3.985,
           "mpjve_cm_s": 20.297, "jitter_1e2_m_s3": 5.897, "mpjre_deg": 3.6049}


def write_rows(folder, skip=None):
    for k, (stem, _) in enumerate(ROWS):
        if stem == skip:
            continue
        m = dict(METRICS, mpjpe_cm=1.0 + k)
        if stem.startswith("ht"):
            m.update(reentry_jump_cm=12.04, reentry_jump_gt_cm=2.94, reentry_window_jump_cm=12.09,
                     reentry_window_jump_gt_cm=3.15, tracked_hand_settled_cm=1.49)
        (folder / f"{stem}.json").write_text(json.dumps(m))


def test_rows_come_in_the_tables_order_with_the_tables_rounding(tmp_path):
    write_rows(tmp_path)
    lines = table(tmp_path).splitlines()
    assert len(lines) == 2 + len(ROWS)
    assert [line.split(" | ")[0].lstrip("| ") for line in lines[2:]] == [label for _, label in ROWS]
    assert [float(line.split(" | ")[2]) for line in lines[2:]] == [1.0 + k for k in range(len(ROWS))]
    mc, ht = lines[2], lines[2 + 4]
    assert mc == "| MC, none | 9.56 | 1.0000 | 4.41 | 3.98 | 20.30 | 5.90 | — | — | — | 3.60 |"
    assert ht == "| HT, none | 9.56 | 5.0000 | 4.41 | 3.98 | 20.30 | 5.90 | 12.04 (2.94) | 12.09 (3.15) | 1.49 | 3.60 |"


def test_a_missing_row_names_its_file(tmp_path):
    write_rows(tmp_path, skip="ht-auto")
    with pytest.raises(SystemExit, match="ht-auto.json: missing"):
        table(tmp_path)


def test_a_file_without_the_metrics_names_itself(tmp_path):
    write_rows(tmp_path)
    (tmp_path / "mc-l2.json").write_text('{"mpjpe_cm": 1.0}')
    with pytest.raises(SystemExit, match="mc-l2.json: not a `nemo eval --json` file"):
        table(tmp_path)


def test_the_table_names_every_row_that_fit_effect_sh_runs():
    """scripts/fit_effect.sh and ROWS list the same rows in the same order (a row added to one
    and not the other would go missing from the table, or fail the script at its end)."""
    script = (Path(__file__).resolve().parents[2] / "scripts" / "fit_effect.sh").read_text()
    stems = re.findall(r'^\s+"([a-z0-9-]+)\|(?:mc|ht)\|', script, flags=re.MULTILINE)
    assert stems == [stem for stem, _ in ROWS]
