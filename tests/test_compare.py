"""Motion-based vs Hs-threshold planning on hand-made per-trip maxima with known answers."""

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from owm_panel import compare
from owm_panel.errors import InputError


def maxima(msi_out, bow, hs_out, hs_site, *, departure=None, msi_in=None):
    n = len(msi_out)
    dep = departure if departure is not None else pd.date_range("2018-10-01 06:00", periods=n,
                                                                  freq="1D")  # fmt: skip
    data = {
        "msi_max_sail_out": np.asarray(msi_out, float),
        "bow_heave_max_operation": np.asarray(bow, float),
        "msi_max_sail_in": np.asarray(msi_in if msi_in is not None else msi_out, float),
        "hs_max_sail_out": np.asarray(hs_out, float),
        "hs_max_operation": np.asarray(hs_site, float),
        "tp_max_sail_out": np.full(n, 6.0), "tp_max_operation": np.full(n, 6.0),
        "wind_max_sail_out": np.full(n, 8.0), "wind_max_operation": np.full(n, 8.0),
    }
    ds = xr.Dataset({k: ("trip", v) for k, v in data.items()},
                    coords={"trip": np.arange(n), "departure": ("trip", np.asarray(dep))})
    for p in ("sail_out", "operation", "sail_in"):
        ds[f"unknown_{p}"] = ("trip", np.zeros(n, bool))
    ds["unknown_sail_out"] = ds["msi_max_sail_out"].isnull()
    ds["unknown_operation"] = ds["bow_heave_max_operation"].isnull()
    return ds


# Eight trips. Motion pair (30 %, 0.6 m) accepts trips 0, 1, 2, 5. Hs maxima are chosen so that
# the Hs pair (1.0, 1.2) accepts 0, 1, 2, 3 (one false positive: 3, one false negative: 5).
M = maxima(
    msi_out=[10, 20, 25, 28, 45, 15, 60, 35],
    bow=[0.3, 0.5, 0.6, 0.9, 0.4, 0.55, 0.8, 0.3],
    hs_out=[0.5, 0.8, 1.0, 0.9, 1.6, 1.1, 2.0, 1.4],
    hs_site=[0.6, 1.0, 1.2, 1.1, 1.8, 1.3, 2.2, 1.5],
)


def test_planners_of_eq12():
    m = compare.motion_decisions(M, msi_limit=30, bow_heave_limit=0.6).values
    assert np.nonzero(m)[0].tolist() == [0, 1, 2, 5]
    h = compare.hs_decisions(M, hs_sail_out_limit=1.0, hs_site_limit=1.2).values
    assert np.nonzero(h)[0].tolist() == [0, 1, 2, 3]
    c = compare.confusion(m, h)
    assert c == {"true_positive": 3 / 8, "true_negative": 3 / 8, "false_positive": 1 / 8,
                 "false_negative": 1 / 8}
    # optional Tp and wind limits of the traditional planner
    assert not compare.hs_decisions(M, hs_sail_out_limit=9, hs_site_limit=9, tp_limit=5).any()
    assert compare.hs_decisions(M, hs_sail_out_limit=9, hs_site_limit=9, wind_limit=8).all()


def test_sweep_counts_and_monotonic():
    sw = compare.threshold_sweep(M)
    assert sw.attrs["n_known"] == 8
    assert int(sw["count"].sel(msi_limit=30, bow_heave_limit=0.6)) == 4
    assert int(sw["count"].sel(msi_limit=100, bow_heave_limit=1.0)) == 8
    assert int(sw["count"].sel(msi_limit=20, bow_heave_limit=0.2)) == 0
    c = sw["count"].values
    assert np.all(np.diff(c, axis=0) >= 0) and np.all(np.diff(c, axis=1) >= 0)


def test_calibration_finds_the_best_agreeing_pair():
    cal = compare.calibrate(M, msi_limits=[30.0], bow_limits=[0.6])
    r = cal.isel(msi_limit=0, bow_heave_limit=0)
    assert int(r["calibration_miss"]) == 0 or abs(int(r["calibration_miss"])) <= 1
    # among Hs pairs accepting 3–5 trips, the best agreement with {0,1,2,5} is e.g. (1.1, 1.3)
    # accepting {0,1,2,3,5}: FP 1, FN 0; or (1.1, 1.3) minus 3 is impossible (3 has lower Hs).
    fp, fn = float(r["false_positive"]) * 8, float(r["false_negative"]) * 8
    assert fp + fn == 1
    assert float(r["hs_sail_out_limit"]) == pytest.approx(1.1)
    assert float(r["hs_site_limit"]) == pytest.approx(1.3)
    shares = [float(r[k]) for k in ("true_positive", "true_negative", "false_positive",
                                    "false_negative")]  # fmt: skip
    assert sum(shares) == pytest.approx(1.0)
    assert float(r["hs_sail_out_min"]) <= 1.1 <= float(r["hs_sail_out_max"])
    assert int(r["n_candidates"]) > 1


@settings(max_examples=40, deadline=None)
@given(st.integers(5, 200), st.integers(0, 10_000))
def test_calibration_never_misses_by_more_than_one_trip(n, seed):
    rng = np.random.default_rng(seed)
    hs_out = rng.gamma(3.0, 0.4, n)
    m = maxima(
        msi_out=np.clip(rng.normal(30 + 15 * hs_out, 8), 0, 100),
        bow=np.clip(rng.normal(0.4 * hs_out, 0.1), 0.01, None),
        hs_out=hs_out, hs_site=hs_out * rng.uniform(0.9, 1.3, n),
    )
    cal = compare.calibrate(m)
    assert np.all(np.abs(cal["calibration_miss"].values) <= 1)
    np.testing.assert_allclose(
        cal["success_rate_motion"], compare.threshold_sweep(m)["success_rate"])
    total = sum(cal[k] for k in ("true_positive", "true_negative", "false_positive",
                                 "false_negative"))  # fmt: skip
    np.testing.assert_allclose(total, 1.0)


def _calibrate_by_definition(m, msi_limit, bow_limit):
    """The module docstring's calibration, by brute force over every Hs pair of the grid:
    candidates accept c − 1 … c + 1 trips (else the nearest count); the best has the fewest
    FP + FN, then the smallest count miss, then the lowest i + j (first in row order)."""
    out, op = m["msi_max_sail_out"].values, m["bow_heave_max_operation"].values
    hs_out, hs_site = m["hs_max_sail_out"].values, m["hs_max_operation"].values
    axis = [np.concatenate([[0.0], v[v > 0]]) for v in
            (np.unique(np.round(hs_out, 3)), np.unique(np.round(hs_site, 3)))]
    go = (out <= msi_limit) & (op <= bow_limit)
    c, n = int(go.sum()), go.size
    pairs = []
    for i, a in enumerate(axis[0]):
        for j, b in enumerate(axis[1]):
            hs_go = (np.round(hs_out, 3) <= a) & (np.round(hs_site, 3) <= b)
            pairs.append((i, j, a, b, int(hs_go.sum()), int((hs_go & go).sum())))
    misses = [abs(total - c) for *_, total, _ in pairs]
    allowed = max(1, min(misses))
    cands = [p for p, miss in zip(pairs, misses, strict=True) if miss <= allowed]
    i, j, a, b, total, tp = min(cands, key=lambda p: ((p[4] - p[5]) + (c - p[5]),
                                                       abs(p[4] - c), p[0] + p[1]))
    return {"hs_sail_out_limit": a, "hs_site_limit": b, "calibration_miss": total - c,
            "n_candidates": len(cands), "true_positive": tp / n,
            "false_positive": (total - tp) / n, "false_negative": (c - tp) / n,
            "hs_sail_out_min": min(p[2] for p in cands),
            "hs_sail_out_max": max(p[2] for p in cands),
            "hs_site_min": min(p[3] for p in cands), "hs_site_max": max(p[3] for p in cands)}


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 40), st.integers(0, 10_000))
def test_calibration_is_its_definition(n, seed):
    """Every pair of the vectorised sweep equals the brute-force reading of the definition
    (ties included: Hs maxima on a coarse 0.1 m grid make many)."""
    rng = np.random.default_rng(seed)
    hs_out = np.round(rng.gamma(3.0, 0.4, n), 1)
    m = maxima(msi_out=np.clip(rng.normal(30 + 15 * hs_out, 8), 0, 100),
               bow=np.clip(rng.normal(0.4 * hs_out, 0.1), 0.01, None), hs_out=hs_out,
               hs_site=np.round(hs_out * rng.uniform(0.9, 1.3, n), 1))
    cal = compare.calibrate(m)
    for ml in compare.MSI_LIMITS[::2]:
        for bl in compare.BOW_LIMITS[::2]:
            got = cal.sel(msi_limit=ml, bow_heave_limit=bl)
            for name, value in _calibrate_by_definition(m, ml, bl).items():
                assert float(got[name]) == pytest.approx(value, abs=1e-12), (name, ml, bl)


def test_unknown_trips_are_counted_apart_and_never_go():
    m = maxima(msi_out=[10, np.nan, 20], bow=[0.3, 0.3, np.nan], hs_out=[0.5, 0.5, 0.5],
               hs_site=[0.5, 0.5, 0.5])
    sw = compare.threshold_sweep(m)
    assert sw.attrs["n_unknown"] == 2 and sw.attrs["n_known"] == 1
    assert float(sw["success_rate"].max()) == 1.0
    assert not compare.motion_decisions(m, msi_limit=100, bow_heave_limit=9).values[1:].any()
    with pytest.raises(InputError, match="no trip has known states"):
        compare.calibrate(maxima(msi_out=[np.nan], bow=[0.1], hs_out=[1], hs_site=[1]))


def test_monthly_rates():
    dep = pd.to_datetime(["2018-10-02", "2018-10-03", "2018-11-04", "2018-11-05", "2018-11-06",
                          "2018-12-01", "2018-12-02", "2018-12-03"])
    m = maxima(msi_out=M["msi_max_sail_out"].values, bow=M["bow_heave_max_operation"].values,
               hs_out=M["hs_max_sail_out"].values, hs_site=M["hs_max_operation"].values,
               departure=dep)
    mr = compare.monthly_rates(m, msi_limit=30, bow_heave_limit=0.6, hs_sail_out_limit=1.0,
                               hs_site_limit=1.2)
    assert list(mr["month"].values) == ["2018-10", "2018-11", "2018-12"]
    # motion go: 0,1,2,5 → Oct 2/2, Nov 1/3, Dec 1/3; Hs go: 0,1,2,3 → Oct 2/2, Nov 2/3, Dec 0/3
    np.testing.assert_allclose(mr["success_rate_motion"], [1.0, 1 / 3, 1 / 3])
    np.testing.assert_allclose(mr["success_rate_hs"], [1.0, 2 / 3, 0.0])


def test_perturbation():
    t = pd.date_range("2018-11-18", periods=3, freq="1h")
    met = xr.Dataset({v: ("time", np.full(3, 350.0 if "dir" in v else 2.0))
                      for v in ("hs_sea", "hs_swell", "tp_sea", "tp_swell", "dir_sea", "dir_swell",
                                "wind_speed", "wind_dir", "water_level", "current_speed",
                                "current_dir")}, coords={"time": t})  # fmt: skip
    up = compare.perturb_metocean(met, inputs=["hs", "mwd"], fraction=0.1)
    np.testing.assert_allclose(up["hs_sea"], 2.2)
    np.testing.assert_allclose(up["dir_sea"], 8.0)  # 350 + 18, wrapped
    np.testing.assert_allclose(up["tp_sea"], 2.0)
    with pytest.raises(InputError, match="unknown metocean input 'waves'"):
        compare.perturb_metocean(met, inputs=["waves"], fraction=0.1)


def _evaluated(msi, feasible, over=None):
    n = len(msi)
    ds = xr.Dataset({"msi_max_sail_out": ("trip", np.asarray(msi, float)),
                     "feasible": ("trip", np.asarray(feasible, bool))},
                    coords={"departure": ("trip", pd.date_range("2018-11-18 06:00", periods=n,
                                                                freq="1h").values)})
    if over is not None:
        ds["over_time_at_sea"] = ("trip", np.asarray(over, bool))
    return ds


def test_route_choice_picks_the_known_best():
    fixed = _evaluated([30, 10, 40, np.nan], [False, True, False, False])
    sheltered = _evaluated([20, 15, 10, 12], [True, True, True, True], over=[0, 0, 1, 0])
    rc = compare.route_choice({"direct": fixed, "sheltered": sheltered})
    # trip 0: sheltered is gentler; trip 1: direct is; trip 2: sheltered does not fit in time;
    # trip 3: direct unknown, sheltered known
    assert rc["route"].values.tolist() == ["sheltered", "direct", "direct", "sheltered"]
    np.testing.assert_array_equal(rc["feasible"], [True, True, False, True])
    assert rc.attrs["success_rate_choice"] == 0.75 and rc.attrs["success_rate_fixed"] == 0.25
    assert rc.attrs["counts"] == str({"direct": 2, "sheltered": 2})
    with pytest.raises(InputError, match="at least two"):
        compare.route_choice({"direct": fixed})
