#!/usr/bin/env python3
"""The cost table by N that plans read (assets/cost/by-n.json), and its check.

  python3 scripts/cost-by-n.py make  [--preset P] [N:SAMPLES ...]   measure, update the table
  python3 scripts/cost-by-n.py check [--preset P] [N:SAMPLES ...]   plan against run, another seed

`make` runs `basins census --preset P --threads 1` (default `quick`) at each
N (two at a time, one per core) and replaces the table's row of that N and
protocol; other rows stay (the N = 100 rows come from longer runs,
docs/analysis.md). `check`
runs the same censuses with seed 2 and prints, for each, the plan's
estimate beside the time the run took: the plan should be within 2x.
Uses target/release/basins (or $BASINS). Standard library only.
"""

import concurrent.futures
import json
import os
import re
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLE = os.path.join(ROOT, "assets", "cost", "by-n.json")
BASINS = os.environ.get("BASINS", os.path.join(ROOT, "target", "release", "basins"))
# Table I's sizes: N = 3 monodisperse, the others bidisperse.
DEFAULT = ["2:400", "3:400", "4:400", "6:400", "8:150", "10:80", "12:60"]


def sizes(n):
    return "mono" if n == 3 else "bi"


PRESET = "quick"


def census(n, samples, seed, workdir):
    out = os.path.join(workdir, f"c{n}-{seed}.json")
    cmd = [BASINS, "census", "--n", str(n), "--sizes", sizes(n), "--samples", str(samples),
           "--preset", PRESET, "--seed", str(seed), "--threads", "1", "--backend", "cpu",
           "--json", out]
    started = time.monotonic()
    run = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.monotonic() - started
    if run.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{run.stderr}")
    plan = next((l for l in run.stderr.splitlines() if l.startswith("plan:")), "")
    with open(out) as f:
        report = json.load(f)
    return cmd, report, wall, plan


def parse(specs):
    pairs = []
    for spec in specs or DEFAULT:
        n, samples = spec.split(":")
        pairs.append((int(n), int(samples)))
    return pairs


def run_all(pairs, seed):
    with tempfile.TemporaryDirectory() as workdir, \
            concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        jobs = [pool.submit(census, n, s, seed, workdir) for n, s in pairs]
        return [j.result() for j in jobs]


def make(pairs):
    table = {"made_by": "", "machine": "", "rows": []}
    if os.path.exists(TABLE):
        with open(TABLE) as f:
            table = json.load(f)
    key = lambda r: (r["n"], json.dumps(r["protocol"], sort_keys=True))  # noqa: E731
    rows = {key(r): r for r in table["rows"]}
    for cmd, report, wall, _ in run_all(pairs, seed=1):
        samples = report["samples"]
        row = {
            "n": report["n"],
            "sizes": report["sizes"],
            "samples": samples,
            "seed": report["seed"],
            "protocol": report["protocol"],
            "md_steps_per_start": report["mean_md_steps"],
            "core_s_per_start": report["elapsed_s"] / samples,
            "unstable": report["unstable"],
            "note": " ".join(os.path.basename(c) if i == 0 else c for i, c in enumerate(cmd[:-2])),
        }
        rows[key(row)] = row
        print(f"N = {report['n']:3}: {report['mean_md_steps']:.3e} MD steps, "
              f"{report['elapsed_s'] / samples:.3f} core-s a start ({samples} starts, {wall:.0f} s)")
    made = f"python3 scripts/cost-by-n.py make --preset {PRESET} " + " ".join(f"{n}:{s}" for n, s in pairs)
    table["made_by"] = "; ".join(x for x in [table.get("made_by", ""), made] if x)
    table["machine"] = machine()
    table["rows"] = [rows[k] for k in sorted(rows)]
    os.makedirs(os.path.dirname(TABLE), exist_ok=True)
    with open(TABLE, "w") as f:
        json.dump(table, f, indent=1)
        f.write("\n")
    print(f"wrote {TABLE}")


def check(pairs):
    print("| N | starts | plan (core-s) | run (core-s) | run / plan | plan's source |")
    print("|---|---|---|---|---|---|")
    worst = 1.0
    for _, report, _, plan in run_all(pairs, seed=2):
        m = re.search(r"on one CPU core \((.*)\)$", plan)
        planned = plan_seconds(plan)
        took = report["elapsed_s"]
        ratio = took / planned if planned else float("nan")
        worst = max(worst, ratio, 1 / ratio if ratio else 1.0)
        print(f"| {report['n']} | {report['samples']} | {planned:.1f} | {took:.1f} | "
              f"{ratio:.2f} | {m.group(1) if m else plan} |")
    print(f"worst factor between plan and run: {worst:.2f} (goal: at most 2)")


def plan_seconds(plan):
    """The core time a plan line states ("... MD steps, 1.5 min on one CPU core")."""
    m = re.search(r"MD steps, ([0-9.]+) (s|min|h|days) on one CPU core", plan)
    if not m:
        return 0.0
    return float(m.group(1)) * {"s": 1, "min": 60, "h": 3600, "days": 86400}[m.group(2)]


def machine():
    cpu = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu}, {os.cpu_count()} logical cores, one census per core"


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in ("make", "check"):
        sys.exit(__doc__)
    args = sys.argv[2:]
    if args[:1] == ["--preset"] and len(args) >= 2:
        PRESET, args = args[1], args[2:]
    {"make": make, "check": check}[sys.argv[1]](parse(args))
