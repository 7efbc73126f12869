"""Shared helpers: the `basins` command line these tests compare against, and
a reader of its CSV."""

import csv
import io
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def cli_path() -> Path:
    """The CLI to compare with: $BASINS_CLI, else the release build of this checkout.
    A missing binary fails the tests (it never skips them)."""
    path = Path(os.environ.get("BASINS_CLI", REPO / "target" / "release" / "basins"))
    if not path.is_file():
        pytest.fail(
            f"the basins CLI is not at {path}: run `cargo build --release` or set BASINS_CLI",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="session")
def cli():
    path = cli_path()

    def run(*args, check=True):
        done = subprocess.run(
            [str(path), *map(str, args)], capture_output=True, text=True, cwd=REPO
        )
        if check and done.returncode != 0:
            raise AssertionError(f"basins {' '.join(map(str, args))} failed:\n{done.stderr}")
        return done

    return run


@pytest.fixture(scope="session")
def repo():
    return REPO


def read_map_csv(text: str):
    """The CSV of `basins map --data` as numpy arrays of shape (height, width),
    one per column by its header name, with the Python package's conventions
    (-1, NaN and False for empty fields, by each column's type in the
    library's table), and `final_positions` from the `fx{i}`, `fy{i}`
    columns. Also returns the header."""
    import basins

    kinds = {c["name"]: c["kind"] for c in basins.MAP_COLUMN_TABLE}
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    header = lines[0].split(",")
    rows = list(csv.DictReader(io.StringIO("\n".join(lines))))
    height = max(int(r["row"]) for r in rows) + 1
    width = max(int(r["col"]) for r in rows) + 1
    n = sum(1 for k in header if k.startswith("fx"))

    def col(name, kind):
        out = []
        for r in rows:
            v = r[name]
            if kind.startswith("real"):
                out.append(float(v) if v != "" else np.nan)
            elif kind == "integer":
                out.append(int(v) if v != "" else -1)
            elif kind == "0/1":
                assert v in ("", "0", "1"), (name, v)
                out.append(v == "1")
            else:
                out.append(v)
        return np.array(out).reshape(height, width)

    arrays = {name: col(name, kinds[name]) for name in header if name in kinds}
    arrays["final_positions"] = np.stack(
        [np.stack([col(f"fx{i}", "real"), col(f"fy{i}", "real")], axis=-1) for i in range(n)],
        axis=-2,
    )
    return arrays, header


def assert_bitwise(a: np.ndarray, b: np.ndarray, name: str):
    """Equal bit for bit (NaN where NaN)."""
    assert a.shape == b.shape, f"{name}: shape {a.shape} != {b.shape}"
    if a.dtype.kind == "f":
        same = (a.view(np.uint64) == b.astype(np.float64).view(np.uint64)) | (
            np.isnan(a) & np.isnan(b)
        )
        assert same.all(), f"{name}: {int((~same).sum())} values differ"
    else:
        assert (a == b).all(), f"{name}: {int((a != b).sum())} values differ"
