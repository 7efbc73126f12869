#!/usr/bin/env python3
"""An independent check that final states are mechanically stable.

Reads `basins census --records` files (JSON lines) or `basins map --data`
CSVs and judges every jammed final state again, in numpy, from the model of
docs/model.md alone (none of the library's code): contacts, rattlers removed
until every backbone disk has 3 contacts, the dynamical matrix of the
backbone built from finite differences of the contact forces (not from the
analytic Hessian the library uses), and its eigenvalues against 1e-8 of the
largest. It also reports the largest net force on a backbone disk.

    python3 scripts/ms-check.py RECORDS.jsonl|MAP.csv ...

Exit status 1 when a state the file calls jammed is not MS here.
"""

import csv
import json
import math
import sys

import numpy as np

RATIO = 1.4
ZERO_MODE = 1e-8
MIN_CONTACTS = 3


def relative_diameters(n, sizes):
    if sizes == "mono":
        return np.ones(n)
    large = n // 2
    return np.array([1.0] * (n - large) + [RATIO] * large)


def contact_forces(x, sigma, members):
    """Forces on every coordinate from the contacts among `members` and the walls."""
    idx = np.array(members)
    pos = x.reshape(-1, 2)[idx]
    sig = sigma[idx]
    d = pos[:, None, :] - pos[None, :, :]
    r = np.sqrt(np.sum(d**2, axis=2))
    c = 0.5 * (sig[:, None] + sig[None, :])
    np.fill_diagonal(r, np.inf)
    overlap = np.where(r < c, (c - r) / c**2, 0.0)
    push = np.sum((overlap / r)[:, :, None] * d, axis=1)
    for axis in range(2):
        low = sig / 2 - pos[:, axis]
        high = sig / 2 - (1.0 - pos[:, axis])
        push[:, axis] += np.where(low > 0, low / sig**2, 0.0)
        push[:, axis] -= np.where(high > 0, high / sig**2, 0.0)
    f = np.zeros_like(x)
    f.reshape(-1, 2)[idx] = push
    return f


def contacts(pos, sigma):
    n = len(sigma)
    count = np.zeros(n, dtype=int)
    pairs = []
    for i in range(n):
        for j in range(i + 1, n):
            if np.linalg.norm(pos[i] - pos[j]) < 0.5 * (sigma[i] + sigma[j]):
                pairs.append((i, j))
        for axis in range(2):
            for side in (pos[i][axis], 1.0 - pos[i][axis]):
                if side < sigma[i] / 2:
                    count[i] += 1
    return pairs, count


def backbone(pos, sigma):
    pairs, walls = contacts(pos, sigma)
    alive = set(range(len(sigma)))
    while True:
        count = {i: walls[i] for i in alive}
        for i, j in pairs:
            if i in alive and j in alive:
                count[i] += 1
                count[j] += 1
        gone = {i for i in alive if count[i] < MIN_CONTACTS}
        if not gone:
            return sorted(alive)
        alive -= gone


def judge(n, sizes, phi, positions):
    a = relative_diameters(n, sizes)
    s = math.sqrt(4.0 * phi / (math.pi * np.sum(a**2)))
    sigma = s * a
    x = np.array(positions, dtype=float)
    members = backbone(x.reshape(-1, 2), sigma)
    if not members:
        return False, float("nan"), float("nan")
    coords = [2 * i + k for i in members for k in range(2)]
    # Central differences of the forces: the dynamical matrix is -dF/dx.
    # The step stays far below the overlaps (~1e-8 sigma at V/N ~ 1e-16),
    # so no contact opens or closes inside it.
    h = 1e-11 * s
    m = np.zeros((len(coords), len(coords)))
    for col, q in enumerate(coords):
        up, down = x.copy(), x.copy()
        up[q] += h
        down[q] -= h
        df = (contact_forces(up, sigma, members) - contact_forces(down, sigma, members)) / (
            up[q] - down[q])
        m[:, col] = -df[coords]
    m = 0.5 * (m + m.T)
    eig = np.linalg.eigvalsh(m)
    stable = bool(eig[0] > ZERO_MODE * eig[-1])
    f = contact_forces(x, sigma, members).reshape(-1, 2)[members]
    net = np.max(np.linalg.norm(f, axis=1))
    return stable, eig[0] / eig[-1], net


def states(path):
    """(label, n, sizes, status, phi, positions) of every final state in `path`."""
    if path.endswith(".csv"):
        n = sizes = None
        with open(path) as fh:
            lines = list(fh)
        for line in lines:
            if line.startswith("# system: N = "):
                words = line.split()
                n, sizes = int(words[4]), words[5]
        rows = csv.DictReader(line for line in lines if not line.startswith("#"))
        for row in rows:
            if row["status"] == "not-run" or row["computed"] != "1":
                continue
            pos = [float(row[f"f{axis}{i}"]) for i in range(n) for axis in "xy"]
            yield (f"pixel ({row['col']}, {row['row']})", n, sizes, row["status"],
                   float(row["phi_j"]), pos)
    else:
        with open(path) as fh:
            header = json.loads(fh.readline())
            n, sizes = header["spec"]["n"], header["spec"]["sizes"]
            for line in fh:
                r = json.loads(line)
                yield (f"start {r['index']}", n, sizes, r["status"], r["phi"], r["positions"])


def main(paths):
    bad = 0
    for path in paths:
        jammed = stable = 0
        worst_mode, worst_force = math.inf, 0.0
        for label, n, sizes, status, phi, pos in states(path):
            if status != "jammed":
                continue
            jammed += 1
            ok, mode, force = judge(n, sizes, phi, pos)
            if ok:
                stable += 1
                worst_mode = min(worst_mode, mode)
                worst_force = max(worst_force, force)
            else:
                bad += 1
                print(f"{path}: {label} jammed but not MS here (lowest mode {mode:.3e} of the largest)")
        print(f"{path}: {stable} of {jammed} jammed states MS by the independent check; "
              f"lowest backbone mode {worst_mode:.3e} of the largest, "
              f"largest net force on a backbone disk {worst_force:.3e}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
