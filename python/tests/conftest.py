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
    with the Python package's conventions (-1 and NaN for empty fields)."""
    lines = [line for line in text.splitlines() if not line.startswith("#")]
    rows = list(csv.DictReader(io.StringIO("\n".join(lines))))
    height = max(int(r["row"]) for r in rows) + 1
    width = max(int(r["col"]) for r in rows) + 1
    n = sum(1 for k in rows[0] if k.startswith("fx"))

    def col(name, kind):
        out = []
        for r in rows:
            v = r[name]
            if kind is float:
                out.append(float(v) if v != "" else np.nan)
            elif kind is int:
                out.append(int(v) if v != "" else -1)
            else:
                out.append(v)
        return np.array(out).reshape(height, width)

    arrays = {
        "status": col("status", str),
        "phi_j": col("phi_j", float),
        "v_per_n": col("v_per_n", float),
        "compression_steps": col("comp_steps", int),
        "md_steps": col("md_steps", int),
        "packing": col("packing", int),
        "polarization": col("polarization", int),
        "permutation": col("permutation", int),
        "microstate": col("microstate", int),
        "n_rattlers": col("n_rattlers", int),
        "computed": col("computed", int).astype(bool),
    }
    if rows[0]["determined"] != "":
        # Unknown (a filled or unfinished pixel) is not determined.
        arrays["determined"] = col("determined", int) == 1
        arrays["outcomes"] = col("outcomes", int)
    starts = np.stack([col("x0", float), col("y0", float)], axis=-1)
    positions = np.stack(
        [np.stack([col(f"fx{i}", float), col(f"fy{i}", float)], axis=-1) for i in range(n)],
        axis=-2,
    )
    arrays["starts"] = starts
    arrays["final_positions"] = positions
    return arrays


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
