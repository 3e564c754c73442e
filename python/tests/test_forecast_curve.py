"""The hidden-hand figure is redrawn from its saved curves (`--replot`), as the model card does."""

import json

import pytest

from nemo_torch.forecast_curve import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_replot_draws_a_png_from_saved_curves(tmp_path):
    curves = [
        {"model": m, "weights": f"{m}.pt", "bin_s": 0.25, "error_cm": [20.0, 15.0, float("nan"), 12.0], "label": f"{m} (test)"}
        for m in ("nemo", "avatarposer")
    ]
    saved = tmp_path / "curves.json"
    saved.write_text(json.dumps(curves))
    png = tmp_path / "figure.png"
    main(["--replot", str(saved), "--png", str(png)])
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_replot_needs_no_weights_but_computing_does(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--png", str(tmp_path / "x.png")])
    assert "--prepared and --weights are required" in capsys.readouterr().err
