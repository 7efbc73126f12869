"""The protocol is declared once, in the library's field table: every field
is a keyword of Protocol(), Scene() and census(), a property of Protocol,
and survives scene -> Python -> pickle -> scene and a CLI flag override
unchanged (tests/fields.rs checks the CLI and scene files on their own)."""

import json
import math
import pickle

import pytest

import basins
from basins import _basins

FIELDS = _basins._protocol_fields()


def probe(field):
    """A value that differs from the reference's (and, but for a switch, the
    standard's), valid with every other field at its probe."""
    kind, standard = field["kind"], field["standard"]
    if kind == "true|false":
        return True
    if kind == "integer":
        return standard + 1
    if standard == 0.0:
        return 1e-7 if field["name"] == "escape" else 1e-26
    return standard * 0.75


def probes():
    return {f["name"]: probe(f) for f in FIELDS}


def same(a, b):
    return type(a) is type(b) and (a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)))


def test_the_table_is_the_protocols_fields():
    names = [f["name"] for f in FIELDS]
    assert names == [f["name"] for f in basins.Protocol.fields()]
    assert len(names) == len(set(names)) >= 13
    standard, reference = basins.Protocol(), basins.Protocol("reference")
    assert standard.preset == "standard" and reference.preset == "reference"
    for f in FIELDS:
        assert same(getattr(standard, f["name"]), f["standard"]), f["name"]
        assert same(getattr(reference, f["name"]), f["reference"]), f["name"]
        assert f["help"] and f["range"] and f["effect"]
        assert f["name"] in dir(standard)


def test_every_field_survives_python_pickle_and_a_scene_file():
    values = probes()
    p = basins.Protocol("reference", **values)
    for name, v in values.items():
        assert same(getattr(p, name), v), name
    assert pickle.loads(pickle.dumps(p)) == p
    scene = basins.Scene(width=4, height=4, protocol=p)
    again = basins.Scene.from_toml(scene.to_toml())
    assert again.protocol == p
    assert pickle.loads(pickle.dumps(again)).protocol == p
    # The keywords of Scene() are the same fields.
    assert basins.Scene(width=4, height=4, preset="reference", **values).protocol == p


def test_every_field_survives_a_cli_flag_override(cli, tmp_path):
    values = probes()
    flags = []
    for name, v in values.items():
        flags += ["--" + name.replace("_", "-"), str(v).lower() if isinstance(v, bool) else repr(v)]
    cli("census", "--n", "2", "--sizes", "bi", "--samples", "1", "--backend", "cpu",
        "--preset", "reference", *flags, "--json", tmp_path / "c.json")
    report = json.loads((tmp_path / "c.json").read_text())
    from_cli = basins.Protocol(**report["protocol"])
    assert from_cli == basins.Protocol("reference", **values)
    # The census keywords reach the same protocol.
    r = basins.census(2, "bi", 1, preset="reference", backend="cpu", **values)
    assert r.protocol == from_cli


def test_unknown_and_mistyped_fields_are_refused_with_the_table():
    with pytest.raises(TypeError, match="unexpected keyword argument 'setle'.*settle"):
        basins.Protocol(setle=True)
    with pytest.raises(TypeError, match="unexpected keyword argument 'k_tool'"):
        basins.Scene(k_tool=1e-20)
    with pytest.raises(TypeError, match="settle takes True or False"):
        basins.Protocol(settle=1)
    with pytest.raises(TypeError, match="saddle_retries takes an integer"):
        basins.Protocol(saddle_retries=2.5)
    with pytest.raises(ValueError, match="saddle_retries = -1 must be 0 to 16"):
        basins.Protocol(saddle_retries=-1)
    with pytest.raises(AttributeError, match="no attribute 'kTol'"):
        basins.Protocol().kTol
    # A field left as None is the preset's.
    assert basins.Protocol(k_tol=None) == basins.Protocol()
