"""Every column of the CSV `basins map --data` writes is a Python array of the
same name with the same values; the finder's results (`basins.run`) carry the
same names. All come from the library's one table (basins.MAP_COLUMNS)."""

import numpy as np

import basins
from conftest import assert_bitwise, read_map_csv

FLAGS = ["--width", "6", "--height", "5", "--preset", "fast", "--nudges", "1"]


def cli_and_python_map(cli, tmp_path):
    path = tmp_path / "cli.csv"
    cli("map", *FLAGS, "--backend", "cpu", "--data", path, "-o", tmp_path / "cli.png")
    m = basins.map(basins.Scene(width=6, height=5, preset="fast", nudges=1), backend="cpu")
    return m, path.read_text()


def test_every_csv_column_is_an_array_of_the_same_name(cli, tmp_path):
    m, text = cli_and_python_map(cli, tmp_path)
    want, header = read_map_csv(text)
    n = m.scene.n
    # The CSV's header is the table, then every label's final position.
    assert header == list(basins.MAP_COLUMNS) + [
        f"f{axis}{i}" for i in range(n) for axis in "xy"
    ]
    arrays = m.arrays()
    for name in basins.MAP_COLUMNS:
        assert name in arrays, f"the CSV's {name} is not in BasinMap.arrays()"
        assert arrays[name] is getattr(m, name)
        assert arrays[name].shape == (5, 6), name
        assert_bitwise(np.asarray(arrays[name]), want[name], name)
    for i in range(n):
        assert_bitwise(m.final_positions[..., i, :], want["final_positions"][..., i, :], f"f{i}")
    # The values are a real map's, not placeholders: every pixel ran, its
    # place and start are the grid's, and the nudges were compared.
    assert (m.col == np.arange(6)[None, :]).all() and (m.row == np.arange(5)[:, None]).all()
    assert_bitwise(m.x0, m.starts[..., 0], "x0")
    assert m.computed.all() and (m.outcomes >= 1).all()
    assert (m.determined == (m.outcomes == 1)).all()
    assert (m.comp_steps > 0).all() and m.compression_steps is m.comp_steps


def test_the_finder_returns_the_run_and_class_columns_by_name():
    scene = basins.Scene(width=3, height=2, preset="fast")
    m = basins.map(scene, backend="cpu")
    starts = np.empty((6, 3, 2))
    partners = iter(scene.partners)
    for i in range(3):
        starts[:, i, :] = m.starts.reshape(6, 2) if i == scene.free else next(partners)
    r = basins.run(starts, scene.protocol, backend="cpu", classify=True)
    plain = basins.run(starts, scene.protocol, backend="cpu")
    scopes = {c["name"]: c["scope"] for c in basins.MAP_COLUMN_TABLE}
    for name, scope in scopes.items():
        if scope == "pixel":
            assert not hasattr(r, name), name
            continue
        got = np.asarray(getattr(r, name))
        assert got.shape == (6,), name
        if name in ("packing", "polarization", "permutation", "microstate"):
            # A fresh catalogue: the same partition of the starts.
            theirs = m.arrays()[name].reshape(6)
            assert all(((got == a) == (theirs == theirs[k])).all() for k, a in enumerate(got))
        else:
            assert_bitwise(got, np.asarray(m.arrays()[name]).reshape(6), name)
        if scope == "class":
            assert getattr(plain, name) is None, f"{name} without classify"
        else:
            assert_bitwise(np.asarray(getattr(plain, name)), got, name)
    assert r.compression_steps is r.comp_steps
