"""`basins.census` is `basins census`: the same JSON but for its wall time."""

import json
import pickle

import numpy as np

import basins


def without_timing(report: dict) -> dict:
    return {k: v for k, v in report.items() if k != "elapsed_s"}


def test_a_census_is_basins_censuss_json(cli, tmp_path):
    cli("census", "--n", "4", "--sizes", "bi", "--samples", "60", "--seed", "3",
        "--preset", "survey", "--backend", "cpu", "--json", tmp_path / "cli.json")
    r = basins.census(4, "bi", 60, seed=3, preset="survey", backend="cpu")
    r.to_json(tmp_path / "py.json")
    want = json.loads((tmp_path / "cli.json").read_text())
    got = json.loads((tmp_path / "py.json").read_text())
    assert without_timing(got) == without_timing(want)
    # The attributes hold the same numbers.
    assert r.samples == 60 and r.n == 4 and r.sizes == "bi"
    assert [p.id for p in r.distinct_packings] == [p["id"] for p in want["distinct_packings"]]
    assert np.array_equal(r.probabilities, [p["fraction"] for p in want["distinct_packings"]])
    assert r.intervals.shape == (len(r.distinct_packings), 2)
    assert (r.intervals[:, 0] <= r.probabilities).all()
    assert (r.probabilities <= r.intervals[:, 1]).all()
    assert r.richness.observed == len(r.distinct_packings)
    assert r.richness.chao1 >= r.richness.observed
    # The accumulation curve ends at the packings seen, and every estimator
    # of the report is there by name; those that only add unseen packings
    # are never below the count (the second jackknife and the curve's fitted
    # asymptote can be).
    ms = sum(p.count for p in r.distinct_packings)
    assert tuple(r.accumulation[-1]) == (ms, len(r.distinct_packings))
    assert {"observed", "chao1", "ichao1", "ace", "jackknife2"} <= set(r.estimates)
    for name in ("chao1", "ichao1", "ace", "jackknife1"):
        assert r.estimates[name] >= len(r.distinct_packings) - 1e-9, name
    assert r.microstates_by_formula == want["microstates_by_formula"]
    p = r.distinct_packings[0].profile
    assert len(p.edges) == len(p.s) + 1 and p.centres.shape == p.s.shape
    # S(l)'s Gamma fit carries its sampling errors, as the JSON does.
    g = r.average_profile.gamma
    assert g.log_errors == tuple(want["average_profile"]["gamma"]["log_errors"])
    assert 0 < g.log_errors[0] < 1 and 0 < g.log_errors[1] < 1
    assert r.spectra["tolerance"] == 1e-6 and r.creeping == tuple(want["creeping"])
    # P_n add up with the unstable and failed share to 1.
    total = r.probabilities.sum() + (r.unstable + r.failed) / r.samples
    assert abs(total - 1) < 1e-12
    back = pickle.loads(pickle.dumps(r))
    assert without_timing(back.json) == without_timing(r.json)
    assert str(back) == str(r)


def test_a_census_with_nudges_reports_its_undetermined_share():
    r = basins.census(3, "mono", 12, preset="fast", nudges=2, backend="cpu")
    assert r.nudges == 2 and r.undetermined is not None
    assert r.undetermined.of == sum(p.count for p in r.distinct_packings)


def test_the_descent_fire_preset_is_descent_with_fire_and_pickles():
    fire = basins.Protocol("descent-fire")
    assert fire.preset == "descent-fire" and fire.fire_resolution and fire.saddle_descent
    descent = basins.Protocol("descent")
    assert not descent.fire_resolution
    assert basins.Protocol("descent", fire_resolution=True) == fire
    assert pickle.loads(pickle.dumps(fire)) == fire
    assert "fire_resolution=true" in fire.describe()
    assert "fire_resolution" not in descent.describe()
