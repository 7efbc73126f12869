"""The Python API's defaults are the library's: the signatures take them from
`basins.DEFAULTS` (the native module's `_defaults()`), which equal the CLI's
`--help` defaults (the CLI reads the same library constants), and a default
the library computes (`eps` from the pixel) is left to it."""

import inspect
import re

import pytest

import basins

# Python keyword -> the CLI's flag, per function and subcommand.
CLI_FLAGS = {
    ("map", "map"): {"refine": "refine", "batch": "batch", "backend": "backend",
                     "precision": "precision", "cpu_lanes": "cpu-lanes"},
    ("census", "census"): {"seed": "seed", "batch": "batch", "bins": "bins",
                           "backend": "backend", "precision": "precision",
                           "cpu_lanes": "cpu-lanes"},
    ("uncertainty", "measure"): {"directions": "directions", "box_side": "box",
                                 "backend": "backend"},
}


def cli_defaults(cli, command):
    """`--flag` -> its `[default: X]` in `basins COMMAND --help`."""
    text = cli(command, "--help").stdout
    out = {}
    # A flag's line is indented at most 6 spaces; its help text, 10.
    for block in re.split(r"\n(?= {1,6}(?:-\w, )?--\w)", text):
        m = re.match(r" {1,6}(?:-\w, )?--([\w-]+)", block)
        d = re.search(r"\[default: ([^\]]+)\]", block)
        if m and d:
            out[m.group(1)] = d.group(1)
    return out


def test_every_signature_default_is_the_librarys():
    checked = 0
    for function, defaults in basins.DEFAULTS.items():
        params = inspect.signature(getattr(basins, function)).parameters
        for name, value in defaults.items():
            assert params[name].default == value, f"{function}({name}=...)"
            checked += 1
    assert checked >= 20
    assert inspect.signature(basins.BasinMap.measures).parameters["box_side"].default == (
        basins.DEFAULTS["measures"]["box_side"]
    )


@pytest.mark.parametrize("function,command", list(CLI_FLAGS))
def test_the_librarys_defaults_are_the_clis(cli, function, command):
    shown = cli_defaults(cli, command)
    for keyword, flag in CLI_FLAGS[(function, command)].items():
        assert flag in shown, f"basins {command} --help shows no default for --{flag}"
        assert str(basins.DEFAULTS[function][keyword]) == shown[flag], (function, keyword)


def test_the_uncertainty_studys_eps_is_the_librarys_for_the_pixel():
    # A pixel of 2^-10: 1e-3 is above half a pixel, so the library runs 4
    # decades and the pixel, not the 6 sizes of a coarse map.
    pixel = 2.0**-10
    narrow = basins.Scene(width=4, height=2, window=(0.5, 0.5 + 4 * pixel, 0.5, 0.5 + 2 * pixel),
                          preset="fast")
    want = [1e-15, 1e-12, 1e-9, 1e-6, pixel]
    assert basins._basins._default_eps(narrow) == want
    assert len(basins._basins._default_eps(basins.Scene(width=4, height=2))) == 6
    seen = []
    r = basins.uncertainty(narrow, directions=1, backend="cpu",
                           progress=lambda done, total: seen.append((done, total)))
    assert list(r.eps) == want
    # The progress total counts the library's sizes: the map, then one
    # nudge per size and pixel.
    total = 4 * 2 * (1 + len(want))
    assert seen and seen[-1] == (total, total)
