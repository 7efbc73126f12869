"""Bad input raises the right exception with the library's message; nothing
crashes the interpreter."""

import numpy as np
import pytest

import basins


def test_bad_scene_text_names_the_line_and_field():
    with pytest.raises(ValueError, match=r"line 1: .*system.*sizes"):
        basins.Scene.from_toml("[system]\nn = 3\n")
    text = basins.Scene().to_toml().replace("b_tilde = 1.0", "b_tilde = -2.0")
    assert text != basins.Scene().to_toml()
    with pytest.raises(ValueError, match=r"protocol.b_tilde"):
        basins.Scene.from_toml(text)
    with pytest.raises(ValueError, match="line"):
        basins.Scene.from_toml("not = [toml")


def test_bad_keywords_raise_value_errors_naming_the_field():
    with pytest.raises(ValueError, match="N = 1 is out of range"):
        basins.Scene(n=1)
    with pytest.raises(ValueError, match="N = 4 needs 3 partner positions"):
        basins.Scene(n=4)
    with pytest.raises(ValueError, match="b_tilde = NaN is not a finite number"):
        basins.Scene(b_tilde=float("nan"))
    with pytest.raises(ValueError, match="dt_tilde"):
        basins.Protocol(dt_tilde=0.9)
    with pytest.raises(ValueError, match="fire_resolution needs saddle_descent"):
        basins.Protocol("quick", fire_resolution=True)
    with pytest.raises(ValueError, match="unknown preset 'speedy'"):
        basins.Scene(preset="speedy")
    with pytest.raises(ValueError, match="outside the box"):
        basins.Scene(partners=[(0.5, 0.5), (1.5, 0.5)])
    with pytest.raises(ValueError, match="length 2"):
        basins.Scene(partners=[(0.1, 0.2, 0.3), (0.4, 0.5, 0.6)])
    with pytest.raises(ValueError, match="width 0"):
        basins.Scene(width=0)
    with pytest.raises(ValueError, match="unknown size classes 'tri'"):
        basins.census(3, "tri", 10)
    with pytest.raises(ValueError, match="unknown backend 'tpu'"):
        basins.map(basins.Scene(width=2, height=2), backend="tpu")
    with pytest.raises(ValueError, match="unknown refine"):
        basins.map(basins.Scene(width=2, height=2), refine="some")


def test_wrong_types_raise_type_errors():
    with pytest.raises(TypeError):
        basins.Scene(n="three")
    with pytest.raises(TypeError):
        basins.map("fig2-b1.toml")
    with pytest.raises(TypeError):
        basins.run("starts")
    with pytest.raises(TypeError):
        basins.run(np.zeros((2, 3, 2)), protocol="fast")
    with pytest.raises(TypeError):
        basins.diff(3, 4)


def test_bad_starts_raise_value_errors():
    with pytest.raises(ValueError, match=r"shape \(M, N, 2\), got \(4, 3\)"):
        basins.run(np.random.default_rng(0).random((4, 3)))
    with pytest.raises(ValueError, match=r"shape \(M, N, 2\), got \(2, 3, 3\)"):
        basins.run(np.random.default_rng(0).random((2, 3, 3)))
    starts = np.random.default_rng(0).random((3, 3, 2))
    starts[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match=r"starts\[1\] has a non-finite coordinate"):
        basins.run(starts)
    starts[1, 2, 0] = 1.5
    with pytest.raises(ValueError, match=r"starts\[1\] has a coordinate 1.5 outside the box"):
        basins.run(starts)
    with pytest.raises(ValueError, match="N = 1 is out of range"):
        basins.run(np.full((2, 1, 2), 0.5))
    with pytest.raises(ValueError, match="M = 0"):
        basins.run(np.zeros((0, 3, 2)))


def test_files_raise_os_errors_and_bad_files_value_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.toml"):
        basins.Scene.load(tmp_path / "nowhere.toml")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not a packing catalogue"):
        basins.map(basins.Scene(width=2, height=2), catalogue=bad)
    m = basins.map(basins.Scene(width=2, height=2, preset="fast"), backend="cpu",
                   catalogue=tmp_path / "n3.json")
    assert (tmp_path / "n3.json").exists() and m.catalogue()["n"] == 3
    with pytest.raises(ValueError, match="catalogue is for N = 3 mono, not N = 4 bi"):
        basins.census(4, "bi", 5, catalogue=tmp_path / "n3.json")
    with pytest.raises(ValueError, match="a is 2 x 2, b is 3 x 2: a diff needs one grid"):
        basins.diff(m, basins.map(basins.Scene(width=3, height=2, preset="fast"), backend="cpu"))


def test_an_f32_cpu_run_is_refused_clearly():
    with pytest.raises(ValueError, match="CPU engine runs in f64 only"):
        basins.map(basins.Scene(width=2, height=2), backend="cpu", precision="f32")
