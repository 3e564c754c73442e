"""A resumed run's log holds each step once (train.drop_log_after)."""

import csv

from nemo_torch.train import LOG_FIELDS, drop_log_after


def test_resuming_drops_the_steps_logged_after_the_checkpoint(tmp_path):
    log = tmp_path / "log.csv"
    with open(log, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LOG_FIELDS)
        for step in range(1, 8):  # stopped at step 7, last checkpoint at 4
            w.writerow([step, f"{step:.1f}"] + [""] * (len(LOG_FIELDS) - 2))
    drop_log_after(str(log), 4)
    rows = list(csv.reader(open(log, newline="")))
    assert rows[0] == LOG_FIELDS
    assert [int(r[0]) for r in rows[1:]] == [1, 2, 3, 4]
    drop_log_after(str(tmp_path / "missing.csv"), 4)  # a fresh run has no log yet
