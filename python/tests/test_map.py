"""`basins.map` is `basins map`: the same arrays, CSV and PNG, bit for bit."""

import pickle

import numpy as np
import pytest

import basins
from conftest import assert_bitwise, read_map_csv


def compare_with_cli(cli, tmp_path, scene_args, scene, **map_kwargs):
    """Run the CLI and the package on one scene; return the package's map after
    checking every array, the CSV text and the PNG bytes."""
    csv_path, png_path = tmp_path / "cli.csv", tmp_path / "cli.png"
    cli("map", *scene_args, "--backend", "cpu", "--data", csv_path, "-o", png_path)
    m = basins.map(scene, backend="cpu", **map_kwargs)
    expected, _ = read_map_csv(csv_path.read_text())
    for name, want in expected.items():
        assert_bitwise(np.asarray(getattr(m, name)), want, name)
    assert_bitwise(m.starts, np.stack([expected["x0"], expected["y0"]], axis=-1), "starts")
    # The whole CSV, provenance lines included (the same engine on the same cores).
    assert m.csv() == csv_path.read_text()
    m.to_csv(tmp_path / "py.csv")
    assert (tmp_path / "py.csv").read_bytes() == csv_path.read_bytes()
    m.to_png(tmp_path / "py.png")
    assert (tmp_path / "py.png").read_bytes() == png_path.read_bytes()
    return m


def test_fig2_at_16x16_is_basins_maps_output(cli, tmp_path):
    scene = basins.Scene(width=16, height=16, preset="fast")
    m = compare_with_cli(
        cli, tmp_path, ["--width", "16", "--height", "16", "--preset", "fast"], scene
    )
    assert m.microstate.shape == (16, 16)
    assert m.final_positions.shape == (16, 16, 3, 2)
    # Without nudges determinacy is unknown everywhere: the CSV's fields are
    # empty, the arrays say "not determined" and -1.
    assert not m.determined.any() and (m.outcomes == -1).all()
    # The Fig. 2 slice at b_tilde = 1: one packing, several microstates, all MS.
    s = m.summary()
    assert s["packings"] == 1 and s["microstates"] >= 6 and s["unstable"] == 0
    assert (m.status == "jammed").all()
    assert np.isfinite(m.phi_j).all() and (m.phi_j > 0.6).all() and (m.phi_j < 0.7).all()


def test_an_n4_scene_with_nudges_and_boundary_refinement_is_basins_maps_output(
    cli, tmp_path, repo
):
    path = repo / "assets" / "scenes" / "n4-bi.toml"
    scene = basins.Scene(basins.Scene.load(path), width=10, height=10, preset="quick", nudges=2)
    m = compare_with_cli(
        cli,
        tmp_path,
        [path, "--width", "10", "--height", "10", "--preset", "quick", "--nudges", "2",
         "--refine", "boundary"],
        scene,
        refine="boundary",
    )
    assert m.determined.dtype == bool and m.determined.any()
    # Known exactly where a pixel was run with its nudges.
    assert ((m.outcomes >= 1) == m.computed).all()
    assert m.final_positions.shape == (10, 10, 4, 2)
    # Boundary refinement fills some pixels and runs the rest.
    assert m.computed.any() and (m.computed | m.filled).all()


def test_keywords_build_the_scene_the_cli_flags_build(cli, tmp_path):
    partners = [(0.3, 0.4), (0.62, 0.55)]
    scene = basins.Scene(
        partners=partners, width=6, height=5, window=(0.1, 0.9, 0.2, 0.8),
        b_tilde=0.3, preset="quick",
    )
    assert scene.partners == partners and scene.protocol.b_tilde == 0.3
    assert scene.protocol.preset == "quick"
    assert scene.title.endswith("run at b_tilde = 0.3")
    compare_with_cli(
        cli, tmp_path,
        ["--partner", "0.3,0.4", "--partner", "0.62,0.55", "--width", "6", "--height", "5",
         "--window", "0.1,0.9,0.2,0.8", "--b-tilde", "0.3", "--preset", "quick"],
        scene,
    )


def test_the_finder_on_a_maps_starts_reaches_the_maps_final_positions():
    scene = basins.Scene(width=5, height=4, preset="fast")
    m = basins.map(scene, backend="cpu")
    starts = np.empty((20, 3, 2))
    # Every label in order: partners keep theirs, the free disk takes the pixel's.
    partners = iter(scene.partners)
    for i in range(3):
        if i == scene.free:
            starts[:, i, :] = m.starts.reshape(20, 2)
        else:
            starts[:, i, :] = next(partners)
    r = basins.run(starts, scene.protocol, backend="cpu", classify=True)
    assert_bitwise(r.final_positions, m.final_positions.reshape(20, 3, 2), "final_positions")
    assert_bitwise(r.phi_j, m.phi_j.reshape(20), "phi_j")
    assert (r.md_steps == m.md_steps.reshape(20)).all()
    assert (r.status == m.status.reshape(20)).all()
    # A fresh catalogue numbers the same partition of the starts.
    mine, theirs = r.microstate, m.microstate.reshape(20)
    assert all((mine == a).tolist() == (theirs == theirs[k]).tolist() for k, a in enumerate(mine))


def test_a_map_pickles_and_saves_with_savez(tmp_path):
    m = basins.map(basins.Scene(width=4, height=3, preset="fast", nudges=1), backend="cpu")
    back = pickle.loads(pickle.dumps(m))
    assert back.csv() == m.csv()
    for name, a in m.arrays().items():
        assert (np.asarray(getattr(back, name)) == np.asarray(a)).all() or name in (
            "phi_j", "v_per_n", "final_positions") and np.array_equal(
                getattr(back, name), a, equal_nan=True), name
    np.savez(tmp_path / "m.npz", **m.arrays())
    z = np.load(tmp_path / "m.npz")
    assert_bitwise(z["final_positions"], m.final_positions, "final_positions")
    assert (z["status"] == m.status).all()
    assert pickle.loads(pickle.dumps(m.scene)) == m.scene


def test_progress_reaches_the_total():
    seen = []
    basins.map(basins.Scene(width=4, height=4, preset="fast"), backend="cpu",
               progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1] == (16, 16)
    assert all(a[0] <= b[0] for a, b in zip(seen, seen[1:]))


def test_a_scene_round_trips_through_toml():
    scene = basins.Scene(n=4, sizes="bi", partners=[(0.7, 0.3), (0.3, 0.7), (0.75, 0.75)],
                         width=7, height=9, nudges=3, escape=1e-9, color="packing")
    assert basins.Scene.from_toml(scene.to_toml()) == scene
    assert scene.n == 4 and scene.sizes == "bi" and scene.diameters == [1.0, 1.0, 1.4, 1.4]
    assert scene.starts.shape == (9, 7, 2)
