"""diff, measures and the uncertainty exponent are the CLI's."""

import json
import re

import numpy as np

import basins


def test_diff_of_two_dampings_is_basins_diffs(cli, tmp_path):
    base = dict(width=10, height=10, preset="quick", nudges=2)
    a = basins.map(basins.Scene(**base), backend="cpu")
    b = basins.map(basins.Scene(**base, b_tilde=0.1), backend="cpu")
    a.to_csv(tmp_path / "a.csv")
    b.to_csv(tmp_path / "b.csv")
    cli("diff", tmp_path / "a.csv", tmp_path / "b.csv", "--json", tmp_path / "cli.json",
        "-o", tmp_path / "cli.png")
    d = basins.diff(tmp_path / "a.csv", tmp_path / "b.csv")
    d.to_json(tmp_path / "py.json")
    d.to_png(tmp_path / "py.png")
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    assert (tmp_path / "py.png").read_bytes() == (tmp_path / "cli.png").read_bytes()
    # From the maps themselves: the same classes, named after the maps.
    e = basins.diff(a, b)
    assert (e.classes == d.classes).all()
    assert e.changed.count == d.changed.count == int((d.classes != "unchanged").sum())
    assert d.changed.count > 0, "b_tilde 1 and 0.1 differ on this slice"
    assert d.changed.count == d.changed_determined.count + d.changed_undetermined.count


def test_measures_are_what_basins_map_prints(cli, tmp_path):
    out = cli("map", "--width", "15", "--height", "15", "--preset", "fast", "--backend", "cpu",
              "-o", tmp_path / "m.png").stdout
    m = basins.map(basins.Scene(width=15, height=15, preset="fast"), backend="cpu")
    e = basins.measures(m)
    line = re.search(r"boundaries: ([\d.]+) of (\d+) boxes of (\d+) px on a boundary, "
                     r"S_b = ([\d.]+), S_bb = ([\d.]+)", out)
    assert line, out
    assert f"{e.boundary_fraction:.3f}" == line[1]
    assert e.boxes == int(line[2]) == 9 and e.box_side == int(line[3]) == 5
    assert f"{e.s_b:.4f}" == line[4] and f"{e.s_bb:.4f}" == line[5]
    assert 0 < e.s_b <= e.s_bb <= np.log(e.outcomes)


def test_the_uncertainty_exponent_is_basins_measures(cli, tmp_path):
    scene = basins.Scene(width=8, height=8, preset="fast")
    cli("measure", "--width", "8", "--height", "8", "--preset", "fast", "--backend", "cpu",
        "--directions", "2", "--eps", "1e-3,1e-2,0.05", "-o", tmp_path / "cli.json")
    u = basins.uncertainty(scene, eps=[1e-3, 1e-2, 0.05], directions=2, backend="cpu")
    want = json.loads((tmp_path / "cli.json").read_text())
    for r in (want, u.report):
        r.pop("elapsed_s")
    assert u.report == want
    assert np.array_equal(u.eps, [1e-3, 1e-2, 0.05])
    assert (np.diff(u.uncertain_fraction) >= 0).all()
    if want["fit"] is not None:
        assert u.alpha == want["fit"]["alpha"]
