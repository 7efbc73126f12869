"""The price of calling the library from Python: `basins.map` against the
`basins map` command for the same 64 x 64 map, both writing the CSV and the
PNG, in alternating rounds on the same machine (the ratio is what counts).

    python python/benchmarks/overhead.py [--side 64] [--rounds 3] [--cli target/release/basins]
"""

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import basins


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--side", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--cli", default="target/release/basins")
    a = ap.parse_args()
    out = Path(tempfile.mkdtemp())
    side = str(a.side)
    cli, py = [], []
    for _ in range(a.rounds):
        t = time.perf_counter()
        subprocess.run(
            [a.cli, "map", "--width", side, "--height", side, "--preset", a.preset,
             "--backend", "cpu", "--data", out / "cli.csv", "-o", out / "cli.png"],
            check=True, capture_output=True,
        )
        cli.append(time.perf_counter() - t)
        t = time.perf_counter()
        m = basins.map(basins.Scene(width=a.side, height=a.side, preset=a.preset), backend="cpu")
        m.to_csv(out / "py.csv")
        m.to_png(out / "py.png")
        py.append(time.perf_counter() - t)
    same = (out / "py.csv").read_bytes() == (out / "cli.csv").read_bytes()
    c, p = statistics.median(cli), statistics.median(py)
    print(f"{a.side}x{a.side} Fig. 2, {a.preset}, cpu ({m.engine}), {a.rounds} rounds")
    print(f"basins map (CLI): median {c:.2f} s  {['%.2f' % x for x in cli]}")
    print(f"basins.map (Python): median {p:.2f} s  {['%.2f' % x for x in py]}")
    print(f"Python / CLI = {p / c:.3f}; CSV identical: {same}")


if __name__ == "__main__":
    main()
