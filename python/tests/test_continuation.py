"""`basins.continuation` is `basins continue`: the same fractions table, the
same tipping matrices and, at every value, the map `basins map` makes."""

import csv
import io
import json

import numpy as np

import basins


def test_the_series_is_the_cli_series(cli, tmp_path):
    scene = basins.Scene(width=8, height=8, preset="quick")
    out = tmp_path / "series"
    cli("continue", "--width", "8", "--height", "8", "--preset", "quick",
        "--vary", "b_tilde=0.1,1,10", "--backend", "cpu", "--out", out)
    c = basins.continuation(scene, "b_tilde", [0.1, 1, 10], backend="cpu")
    assert c.field == "b_tilde"
    assert list(c.values) == [0.1, 1.0, 10.0]
    assert c.fractions_csv() == (out / "fractions.csv").read_text()
    rows = list(csv.DictReader(io.StringIO(c.fractions_csv())))
    assert len(c.fractions["fraction"]) == len(rows)
    assert np.array_equal(c.fractions["fraction"], [float(r["fraction"]) for r in rows])
    assert c.fractions["band"] == [r["band"] for r in rows]
    # The stacked table: every value's fractions sum to 1.
    assert np.allclose(c.fractions["matrix"].sum(axis=1), 1.0)
    stems = ["00-b_tilde=0.1", "01-b_tilde=1", "02-b_tilde=10"]
    for m, stem in zip(c.maps, stems):
        assert m.csv() == (out / f"map-{stem}.csv").read_text()
    cli_matrices = json.loads((out / "tipping.json").read_text())
    assert len(c.tipping) == len(cli_matrices) == 2
    for t, want in zip(c.tipping, cli_matrices):
        assert np.array_equal(t["counts"], np.array(want["counts"]))
        rows_with_starts = t["counts"].sum(axis=1) > 0
        assert np.allclose(t["fraction"][rows_with_starts].sum(axis=1), 1.0)
        assert np.isnan(t["fraction"][~rows_with_starts]).all()
    assert c.catalogue() == json.loads((out / "catalogue.json").read_text())
    c.write_movie(tmp_path / "m.apng", frame_ms=500)
    assert (tmp_path / "m.apng").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_equal_values_give_identity_matrices():
    scene = basins.Scene(width=6, height=6, preset="quick")
    c = basins.continuation(scene, "b_tilde", [1, 1], backend="cpu")
    t = c.tipping[0]
    assert np.array_equal(t["fraction"], np.eye(len(t["classes"])))
    assert t["counted"] == 36


def test_a_field_that_is_not_one_is_refused():
    import pytest

    with pytest.raises(ValueError, match="no protocol field named 'damping'"):
        basins.continuation(basins.Scene(width=4, height=4), "damping", [1, 2])
    with pytest.raises(ValueError, match="must be positive"):
        basins.continuation(basins.Scene(width=4, height=4), "b_tilde", [1, -2])
