"""Per-trip criteria, explanations, daily table and the Figure-10 window grid (owm_panel.windows).

Trips are hand-made ``trips/1`` datasets whose maxima, flags, first failures and unknowns are
known by construction; daylight is checked against the NOAA solar equations written out here.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from owm_panel.errors import DataFileError, InputError
from owm_panel.windows import (
    Criteria,
    apply_criteria,
    daily_table,
    evaluate_trips,
    explain,
    format_grid,
    phase_maxima,
    window_grid,
)

NAN = math.nan
STEP = np.timedelta64(10, "m")
HORNS_REV_3 = (7.744, 55.65)  # the seed's Table 1 site (lon, lat)


def make_trips(trips, *, n_step=None):
    """A trips/1 dataset from per-trip lists of (phase, msi, bow_heave, state_unknown).

    Step ``k`` of every trip is at departure + 10 min·k, at lat 55.48 + 0.01·k, lon 8.40 − 0.05·k,
    with Hs = 1 + 0.1·k; trips are padded with phase −1 steps full of nonsense values.
    """
    n_step = n_step or max(len(t["steps"]) for t in trips)
    n_trip = len(trips)
    phase = np.full((n_trip, n_step), -1, np.int8)
    msi = np.full((n_trip, n_step), 99.0)  # padding: must be ignored
    bow = np.full((n_trip, n_step), 9.0)
    unknown = np.ones((n_trip, n_step), bool)
    for i, trip in enumerate(trips):
        for k, (p, m, b, u) in enumerate(trip["steps"]):
            phase[i, k], msi[i, k], bow[i, k], unknown[i, k] = p, m, b, u
    departure = np.array([np.datetime64(t["departure"], "ns") for t in trips])
    k = np.arange(n_step)
    time = departure[:, None] + k[None, :] * STEP
    lat = np.broadcast_to(55.48 + 0.01 * k, (n_trip, n_step))
    lon = np.broadcast_to(8.40 - 0.05 * k, (n_trip, n_step))
    hs = np.broadcast_to(1.0 + 0.1 * k, (n_trip, n_step)).copy()
    dims = ("trip", "step")
    return xr.Dataset(
        {
            "departure": (("trip",), departure),
            "time": (dims, time),
            "phase": (dims, phase),
            "lon": (dims, lon),
            "lat": (dims, lat),
            "msi": (dims, msi),
            "bow_heave": (dims, bow),
            "hs": (dims, hs),
            "hs_sea": (dims, hs.copy()),
            "tp_sea": (dims, np.full((n_trip, n_step), 6.0)),
            "state_unknown": (dims, unknown),
        },
        attrs={"owm_panel_schema": "trips/1"},
    )


def out(m, u=False):
    return (0, m, 5.0, u)  # bow heave in transit is not a criterion: make it large


def op(b, u=False):
    return (1, 80.0, b, u)  # MSI at the site is not a criterion either


def back(m, u=False):
    return (2, m, 5.0, u)


# Trip catalogue; values chosen so the expected outcome is read off by eye.
FEASIBLE = {"departure": "2018-11-18T06:00",
            "steps": [out(5), out(12), out(8), op(0.30), op(0.41), op(0.2), back(20), back(15)]}
FIRST_NOT_MAX = {"departure": "2018-11-18T07:00",  # first exceedance 30 at step 1, not the 40
                 "steps": [out(10), out(30), out(26), out(40), op(0.9), back(70)]}
OPERATION_EQUAL = {"departure": "2018-11-18T08:00",  # 25 = 25 and 0.60 = 0.60 are feasible
                   "steps": [out(25.0), out(25.0), op(0.60), op(0.61), op(0.62), back(50.0)]}
NAN_SAIL_IN = {"departure": "2018-11-19T06:00",
               "steps": [out(10), op(0.5), op(0.5), back(10), back(NAN), back(12)]}
SAIL_IN_FAILS = {"departure": "2018-11-19T07:00",
                 "steps": [out(10), op(0.5), back(40), back(61), back(55)]}
UNKNOWN_OUT_FLAG = {"departure": "2018-11-19T08:00",  # state_unknown with a stale MSI value
                    "steps": [out(10), out(11, True), op(0.5), back(10)]}
FAIL_THEN_UNKNOWN = {"departure": "2018-11-19T09:00",
                     "steps": [out(31), op(NAN), op(0.5), back(10)]}
NO_OPERATION = {"departure": "2018-11-20T06:00", "steps": [out(10), back(10)]}


@pytest.fixture
def catalogue():
    trips = [FEASIBLE, FIRST_NOT_MAX, OPERATION_EQUAL, NAN_SAIL_IN, SAIL_IN_FAILS,
             UNKNOWN_OUT_FLAG, FAIL_THEN_UNKNOWN, NO_OPERATION]
    return make_trips(trips, n_step=10)


def at(k):
    """Time, lon, lat of step k of a trip departing at ``departure``."""
    return k * STEP, 8.40 - 0.05 * k, 55.48 + 0.01 * k


# --------------------------------------------------------------------------------------------
# Criteria
# --------------------------------------------------------------------------------------------
def test_criteria_defaults_are_the_seed_table_2():
    c = Criteria()
    assert (c.msi_sail_out_limit, c.msi_sail_in_limit, c.require_sail_in) == (25.0, 50.0, True)
    assert c.bow_heave_limit == 0.60  # (4 − 1) × 0.20 m, exactly
    assert Criteria(rungs=5, rung_spacing=0.25).bow_heave_limit == 1.0
    assert Criteria(bow_heave_limit_override=0.8).bow_heave_limit == 0.8
    with pytest.raises(TypeError):
        Criteria(30.0)  # keyword-only


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("msi_sail_out_limit", 0.0, "(0, 100]"),
        ("msi_sail_out_limit", 101.0, "(0, 100]"),
        ("msi_sail_in_limit", NAN, "(0, 100]"),
        ("rung_spacing", -0.2, "> 0"),
        ("rungs", 1, "integer ≥ 2"),
        ("rungs", 3.5, "integer ≥ 2"),
        ("bow_heave_limit_override", 0.0, "> 0"),
        ("require_sail_in", "yes", "true or false"),
    ],
)
def test_criteria_refuse_out_of_range_fields(field, value, expected):
    with pytest.raises(InputError) as error:
        Criteria(**{field: value})
    message = str(error.value)
    assert f"'{field}'" in message and repr(value) in message and expected in message
    assert "\n" not in message


# --------------------------------------------------------------------------------------------
# evaluate_trips on hand-made trips
# --------------------------------------------------------------------------------------------
def test_phase_maxima_ignore_padding_and_other_phases(catalogue):
    ev = evaluate_trips(catalogue, Criteria())
    np.testing.assert_array_equal(ev["msi_max_sail_out"].values[:3], [12.0, 40.0, 25.0])
    np.testing.assert_array_equal(ev["bow_heave_max_operation"].values[:3], [0.41, 0.9, 0.62])
    np.testing.assert_array_equal(ev["msi_max_sail_in"].values[:3], [20.0, 70.0, 50.0])
    # Hs = 1 + 0.1 k: sail-out steps 0–2 and operation steps 3–5 of the first trip.
    assert ev["hs_max_sail_out"].values[0] == pytest.approx(1.2)
    assert ev["hs_max_operation"].values[0] == pytest.approx(1.5)
    # The padding (MSI 99, bow heave 9 m, state unknown) changed nothing:
    assert not ev["unknown"].values[0] and ev["feasible"].values[0]
    assert ev["failure"].values[0] == ""


def test_first_failure_is_the_first_exceeding_step_not_the_maximum(catalogue):
    ev = evaluate_trips(catalogue, Criteria())
    one = ev.isel(trip=1)
    delay, lon, lat = at(1)
    assert str(one["failure"].values) == "sail-out MSI"
    assert one["failure_value"].values == 30.0
    assert one["failure_time"].values == np.datetime64("2018-11-18T07:00") + delay
    assert float(one["failure_lon"]) == pytest.approx(lon)
    assert float(one["failure_lat"]) == pytest.approx(lat)
    assert [bool(one[f].values) for f in ("feasible_sail_out", "feasible_operation",
                                          "feasible_sail_in", "feasible")] == [False] * 4


def test_value_equal_to_its_limit_is_feasible(catalogue):
    ev = evaluate_trips(catalogue, Criteria())
    one = ev.isel(trip=2)
    assert bool(one["feasible_sail_out"]) and bool(one["feasible_sail_in"])  # 25 ≤ 25, 50 ≤ 50
    assert str(one["failure"].values) == "operation bow heave"
    assert float(one["failure_value"]) == 0.61  # 0.60 at step 2 passed
    assert one["failure_time"].values == np.datetime64("2018-11-18T08:00") + at(3)[0]
    relaxed = evaluate_trips(catalogue, Criteria(bow_heave_limit_override=0.62)).isel(trip=2)
    assert bool(relaxed["feasible"]) and str(relaxed["failure"].values) == ""


def test_nan_in_sail_in_keeps_trip_feasible_only_when_sail_in_is_not_required(catalogue):
    required = evaluate_trips(catalogue, Criteria(require_sail_in=True)).isel(trip=3)
    assert bool(required["unknown"]) and not bool(required["feasible"])
    assert not bool(required["feasible_sail_in"])
    assert np.isnan(float(required["msi_max_sail_in"]))  # no data is not a maximum of 12
    assert str(required["unknown_phase"].values) == "sail-in"
    assert required["unknown_time"].values == np.datetime64("2018-11-19T06:00") + at(4)[0]
    assert str(required["failure"].values) == ""

    free = evaluate_trips(catalogue, Criteria(require_sail_in=False)).isel(trip=3)
    assert bool(free["feasible"]) and not bool(free["unknown"])
    assert not bool(free["feasible_sail_in"])  # still reported, just not deciding


def test_sail_in_failure_counts_only_when_required(catalogue):
    required = evaluate_trips(catalogue, Criteria()).isel(trip=4)
    assert str(required["failure"].values) == "sail-in MSI"
    assert float(required["failure_value"]) == 61.0
    free = evaluate_trips(catalogue, Criteria(require_sail_in=False)).isel(trip=4)
    assert bool(free["feasible"]) and str(free["failure"].values) == ""


def test_unknown_states_are_never_feasible(catalogue):
    ev = evaluate_trips(catalogue, Criteria(msi_sail_out_limit=100, msi_sail_in_limit=100,
                                            bow_heave_limit_override=10.0))
    # state_unknown with a (stale) MSI value below every limit:
    assert bool(ev["unknown"].values[5]) and not bool(ev["feasible"].values[5])
    assert str(ev["unknown_phase"].values[5]) == "sail-out"
    assert np.isnan(ev["msi_max_sail_out"].values[5])
    # A trip without operation steps cannot be judged either.
    assert bool(ev["unknown"].values[7]) and not bool(ev["feasible"].values[7])
    assert str(ev["unknown_phase"].values[7]) == "operation"
    assert np.isnat(ev["unknown_time"].values[7])


def test_known_failure_is_reported_even_when_the_trip_is_unknown(catalogue):
    one = evaluate_trips(catalogue, Criteria()).isel(trip=6)
    assert bool(one["unknown"]) and not bool(one["feasible"])
    assert str(one["failure"].values) == "sail-out MSI" and float(one["failure_value"]) == 31.0
    assert str(one["unknown_phase"].values) == "operation"


def test_evaluated_dataset_keeps_the_steps_attributes_and_survives_netcdf(catalogue, tmp_path):
    ev = evaluate_trips(catalogue, Criteria())
    assert ev["msi"].dims == ("trip", "step")  # trips plus the per-trip variables
    assert ev["msi_max_sail_out"].attrs["units"] == "percent"
    assert ev["failure_lat"].attrs["units"] == "degrees_north"
    assert ev.attrs["bow_heave_limit"] == 0.6 and ev.attrs["require_sail_in"] == 1
    path = tmp_path / "evaluated.nc"
    ev.to_netcdf(path)
    with xr.open_dataset(path) as back_:
        assert list(back_["failure"].values[:3]) == ["", "sail-out MSI", "operation bow heave"]
        np.testing.assert_array_equal(back_["feasible"].values, ev["feasible"].values)
        assert back_["failure_time"].values[1] == ev["failure_time"].values[1]


def test_missing_variable_is_named(catalogue):
    with pytest.raises(DataFileError, match="variable 'bow_heave' is missing"):
        phase_maxima(catalogue.drop_vars("bow_heave"))
    bad = catalogue.copy()
    bad["phase"] = bad["phase"].where(bad["phase"] != 2, 3)
    with pytest.raises(DataFileError, match="'phase' is 3 at trip 0, step 6"):
        phase_maxima(bad)


def brute_force(trips, criteria):
    """Per-trip reference written as plain loops, independent of the vectorised code."""
    limits = criteria.limits
    required = criteria.required
    results = []
    for i in range(trips.sizes["trip"]):
        t = trips.isel(trip=i)
        phase, msi, bow = t["phase"].values, t["msi"].values, t["bow_heave"].values
        unknown_flag = t["state_unknown"].values
        steps = list(range(phase.size))
        maxima, unknown, fails = [], [], []
        for p in range(3):
            value = bow if p == 1 else msi
            mine = [k for k in steps if phase[k] == p]
            bad = [k for k in mine if unknown_flag[k] or np.isnan(value[k])]
            good = [k for k in mine if k not in bad]
            unknown.append(bool(bad) or not mine)
            maxima.append(NAN if unknown[-1] else max(value[k] for k in good))
            over = [k for k in good if value[k] > limits[p]]
            fails.append(over[0] if over and required[p] else None)
        feasible_phase = [not np.isnan(m) and m <= limits[p] for p, m in enumerate(maxima)]
        candidates = [(t["time"].values[k], p, k) for p, k in enumerate(fails) if k is not None]
        first = min(candidates) if candidates else None
        results.append({
            "max": maxima,
            "feasible": all(f for f, r in zip(feasible_phase, required, strict=True) if r),
            "unknown": any(u for u, r in zip(unknown, required, strict=True) if r),
            "failure_step": None if first is None else first[2],
            "failure_phase": None if first is None else first[1],
        })
    return results


def random_trips(rng, n_trip=60):
    trips = []
    for i in range(n_trip):
        lengths = rng.integers(1, 6, size=3)
        lengths[1:] *= rng.random(2) > 0.05  # now and then a trip without operation or sail-in
        steps = []
        for p, n in enumerate(lengths):
            for _ in range(n):
                value = (rng.uniform(0, 32), rng.uniform(0, 0.65), rng.uniform(0, 55))[p]
                value = round(value, 1) if rng.random() < 0.3 else value  # ties with limits
                if rng.random() < 0.03:
                    value = NAN
                steps.append((p, value, 5.0, False) if p != 1 else (p, 80.0, value, False))
            if rng.random() < 0.05 and steps:
                steps[-1] = (*steps[-1][:3], True)
        trips.append({"departure": np.datetime64("2018-10-01T06") + np.timedelta64(i, "h"),
                      "steps": steps})
    return make_trips(trips, n_step=16)


@pytest.mark.parametrize(
    "criteria",
    [Criteria(), Criteria(msi_sail_out_limit=40, bow_heave_limit_override=0.5),
     Criteria(msi_sail_out_limit=10, msi_sail_in_limit=30, require_sail_in=False),
     Criteria(msi_sail_out_limit=30.0, rungs=2, rung_spacing=0.4)],
)
def test_reusing_phase_maxima_matches_a_brute_force_loop(rng, criteria):
    trips = random_trips(rng)
    maxima = phase_maxima(trips)
    ev = apply_criteria(maxima, criteria)
    reference = brute_force(trips, criteria)
    for i, ref in enumerate(reference):
        np.testing.assert_array_equal(
            [ev["msi_max_sail_out"].values[i], ev["bow_heave_max_operation"].values[i],
             ev["msi_max_sail_in"].values[i]], ref["max"])
        assert bool(ev["feasible"].values[i]) == ref["feasible"]
        assert bool(ev["unknown"].values[i]) == ref["unknown"]
        if ref["failure_step"] is None:
            assert ev["failure"].values[i] == ""
        else:
            k = ref["failure_step"]
            assert ev["failure"].values[i] == ("sail-out MSI", "operation bow heave",
                                               "sail-in MSI")[ref["failure_phase"]]
            assert ev["failure_time"].values[i] == trips["time"].values[i, k]
            value = trips["bow_heave" if ref["failure_phase"] == 1 else "msi"].values[i, k]
            assert ev["failure_value"].values[i] == value


# --------------------------------------------------------------------------------------------
# explain and daily_table
# --------------------------------------------------------------------------------------------
def test_explain_says_why(catalogue):
    ev = evaluate_trips(catalogue, Criteria())
    assert explain(ev, 0) == ("feasible: max sail-out MSI 12 % ≤ 25 %, max bow heave 0.41 m ≤ "
                              "0.60 m, max sail-in MSI 20 % ≤ 50 %")
    assert explain(ev, 1) == "sail-out MSI 30 % at 07:10 (55.49° N, 8.35° E) exceeds 25 %"
    assert explain(ev, "2018-11-18T08:00") == (
        "operation bow heave 0.61 m at 08:30 (55.51° N, 8.25° E) exceeds 0.60 m")
    assert explain(ev, 3) == ("unknown: no data in the sail-in at 06:40 (55.52° N, 8.20° E): "
                              "msi is NaN (not judged feasible)")
    assert explain(ev, 6) == ("sail-out MSI 31 % at 09:00 (55.48° N, 8.40° E) exceeds 25 %; "
                              "also no data in the operation at 09:10 (55.49° N, 8.35° E): "
                              "bow_heave is NaN (not judged feasible)")
    assert explain(ev, 7) == "unknown: the trip has no operation step (not judged feasible)"
    free = evaluate_trips(catalogue, Criteria(require_sail_in=False))
    assert explain(free, 3) == ("feasible: max sail-out MSI 10 % ≤ 25 %, max bow heave 0.50 m ≤ "
                                "0.60 m; sail-in not required (sail-in MSI unknown)")
    with pytest.raises(InputError, match="no trip departs at 2018-11-21T07:00"):
        explain(ev, "2018-11-21T07:00")


def test_explain_names_missing_metocean_inputs(catalogue):
    trips = catalogue.copy(deep=True)
    trips["tp_sea"][5, 1] = NAN  # the unknown step of UNKNOWN_OUT_FLAG
    ev = evaluate_trips(trips, Criteria())
    assert explain(ev, 5) == ("unknown: no data in the sail-out at 08:10 (55.49° N, 8.35° E): "
                              "tp_sea is NaN (not judged feasible)")
    calm = trips.copy(deep=True)
    calm["hs_sea"][5, 1] = 0.0  # a calm partition needs no period: nothing to blame
    assert explain(evaluate_trips(calm), 5) == (
        "unknown: no data in the sail-out at 08:10 (55.49° N, 8.35° E) (not judged feasible)")


def test_explain_does_not_print_an_exceedance_as_equal():
    trips = make_trips([{"departure": "2018-11-18T06:00",
                         "steps": [out(25.3), op(0.604), back(10)]}])
    ev = evaluate_trips(trips, Criteria())
    assert explain(ev, 0) == "sail-out MSI 25.3 % at 06:00 (55.48° N, 8.40° E) exceeds 25.0 %"


def test_daily_table_counts_unknown_apart(catalogue):
    table = daily_table(evaluate_trips(catalogue, Criteria()))
    assert list(table.index.strftime("%Y-%m-%d")) == ["2018-11-18", "2018-11-19", "2018-11-20"]
    assert table["departures"].tolist() == [3, 4, 1]
    assert table["feasible"].tolist() == [1, 0, 0]
    assert table["unknown"].tolist() == [0, 3, 1]
    assert table["not_feasible"].tolist() == [2, 1, 0]
    assert table["feasible_departures"].tolist() == ["06:00", "", ""]
    free = daily_table(evaluate_trips(catalogue, Criteria(require_sail_in=False)))
    assert free["feasible_departures"].tolist() == ["06:00", "06:00 07:00", ""]


# --------------------------------------------------------------------------------------------
# Figure 10 grid
# --------------------------------------------------------------------------------------------
def noaa_zenith(when, lon, lat):
    """Solar zenith [°] from NOAA GML's "General Solar Position Calculations" (fractional year)."""
    when = np.datetime64(when, "s")
    day = when.astype("datetime64[D]")
    year = day.astype("datetime64[Y]")
    doy = int((day - year.astype("datetime64[D]")).astype(int)) + 1
    hour = (when - day).astype(int) / 3600.0
    days_in_year = ((year + 1).astype("datetime64[D]") - year.astype("datetime64[D]")).astype(int)
    g = 2 * math.pi / days_in_year * (doy - 1 + (hour - 12) / 24)
    eqtime = 229.18 * (0.000075 + 0.001868 * math.cos(g) - 0.032077 * math.sin(g)
                       - 0.014615 * math.cos(2 * g) - 0.040849 * math.sin(2 * g))
    decl = (0.006918 - 0.399912 * math.cos(g) + 0.070257 * math.sin(g)
            - 0.006758 * math.cos(2 * g) + 0.000907 * math.sin(2 * g)
            - 0.002697 * math.cos(3 * g) + 0.00148 * math.sin(3 * g))
    true_solar_minutes = hour * 60 + eqtime + 4 * lon
    ha = math.radians(true_solar_minutes / 4 - 180)
    phi = math.radians(lat)
    cos_zenith = math.sin(phi) * math.sin(decl) + math.cos(phi) * math.cos(decl) * math.cos(ha)
    return math.degrees(math.acos(cos_zenith)), eqtime, decl


def noaa_sunrise_minutes(date, lon, lat):
    """Sunrise [min after 00 UTC] from the same NOAA document, refined once at the event hour."""
    minutes = 420.0
    for _ in range(3):
        _, eqtime, decl = noaa_zenith(np.datetime64(date, "m") + int(minutes), lon, lat)
        phi = math.radians(lat)
        ha = math.degrees(math.acos(math.cos(math.radians(90.833)) / (math.cos(phi)
                                    * math.cos(decl)) - math.tan(phi) * math.tan(decl)))
        minutes = 720 - 4 * (lon + ha) - eqtime
    return minutes


def test_daylight_at_horns_rev_3_matches_the_noaa_equations():
    lon, lat = HORNS_REV_3
    time = np.arange("2018-11-18T00", "2018-11-23T00", dtype="datetime64[h]")
    values = np.full(time.size, 0.3)
    grid = window_grid(time, bow_heave_site=values, msi_max_out=values, msi_max_in=values,
                       site_lon=lon, site_lat=lat, criteria=Criteria())
    sunrise = grid["sunrise"].sel(date="2018-11-21").values
    reference = noaa_sunrise_minutes("2018-11-21", lon, lat)  # 07:15 UTC at the turbine
    minutes = (sunrise - np.datetime64("2018-11-21", "ns")) / np.timedelta64(1, "m")
    assert minutes == pytest.approx(reference, abs=2.0)
    assert 7 * 60 + 10 < minutes < 7 * 60 + 20
    expected = np.array([[noaa_zenith(d + np.timedelta64(h, "h"), lon, lat)[0] < 90.833
                          for h in range(24)] for d in grid["date"].values.astype("datetime64[h]")])
    np.testing.assert_array_equal(grid["daylight"].values, expected)
    assert grid["daylight"].sel(date="2018-11-21").values.nonzero()[0].tolist() == list(
        range(8, 16))


def test_daylight_east_of_greenwich_spans_two_utc_days():
    # Off Taiwan (120° E) the sun rises before midnight UTC: daylight wraps the UTC day.
    lon, lat = 120.0, 24.0
    time = np.arange("2019-06-10T00", "2019-06-12T00", dtype="datetime64[h]")
    values = np.zeros(time.size)
    grid = window_grid(time, bow_heave_site=values, msi_max_out=values, msi_max_in=values,
                       site_lon=lon, site_lat=lat)
    expected = np.array([[noaa_zenith(d + np.timedelta64(h, "h"), lon, lat)[0] < 90.833
                          for h in range(24)] for d in grid["date"].values.astype("datetime64[h]")])
    np.testing.assert_array_equal(grid["daylight"].values, expected)
    assert grid["daylight"].values[0, 0] and grid["daylight"].values[0, 23]


@pytest.fixture
def small_grid():
    time = np.array(["2018-11-21T06", "2018-11-21T08", "2018-11-22T06", "2018-11-22T07",
                     "2018-11-22T08", "2018-11-21T07"], dtype="datetime64[h]")
    return window_grid(
        time,
        bow_heave_site=[0.50, 0.70, NAN, 0.60, 0.10, 0.61],
        msi_max_out=[10, 26, 25, 30, NAN, 1],
        msi_max_in=[50, 51, 0, 0, 0, NAN],
        site_lon=HORNS_REV_3[0], site_lat=HORNS_REV_3[1], criteria=Criteria(), hours=[6, 7, 8],
    )


def test_window_grid_places_values_and_judges_them(small_grid, tmp_path):
    grid = small_grid
    assert grid.sizes == {"date": 2, "hour": 3}
    assert grid["hour"].values.tolist() == [6, 7, 8]
    np.testing.assert_array_equal(grid["bow_heave_site"].values, [[0.5, 0.61, 0.7],
                                                                  [NAN, 0.6, 0.1]])
    np.testing.assert_array_equal(grid["ok_bow_heave_site"].values, [[True, False, False],
                                                                     [False, True, True]])
    np.testing.assert_array_equal(grid["ok_msi_max_out"].values, [[True, True, False],
                                                                  [True, False, False]])
    np.testing.assert_array_equal(grid["ok_msi_max_in"].values, [[True, False, False],
                                                                 [True, True, True]])
    np.testing.assert_array_equal(grid["daylight"].values, [[False, False, True]] * 2)
    assert grid["msi_max_out"].attrs["units"] == "percent"
    assert grid.attrs["msi_sail_out_limit"] == 25.0
    grid.to_netcdf(tmp_path / "windows.nc")
    with xr.open_dataset(tmp_path / "windows.nc") as back_:
        assert back_["hour"].values.tolist() == [6, 7, 8]  # still integers, not timedeltas
        np.testing.assert_array_equal(back_["ok_msi_max_in"].values, grid["ok_msi_max_in"].values)
        assert back_["sunrise"].values[0] == grid["sunrise"].values[0]


def test_format_grid_renders_one_character_per_cell(small_grid):
    assert format_grid(small_grid) == "\n".join([
        "Bow heave at the site [m], limit 0.60 m",
        "           000",
        "           678",
        "2018-11-21 .xX",
        "2018-11-22 ?.+",
        "",
        "Max MSI Port→Site [%], limit 25 %",
        "           000",
        "           678",
        "2018-11-21 ..X",
        "2018-11-22 .x?",
        "",
        "Max MSI Site→Port [%], limit 50 %",
        "           000",
        "           678",
        "2018-11-21 .?X",
        "2018-11-22 ..+",
        "",
        "Legend: + ok, X exceeded, ? no data (day); . ok, x exceeded, ? no data (night). "
        "Hours UTC.",
    ])


def test_window_grid_refuses_bad_series():
    time = np.array(["2018-11-21T06:00", "2018-11-21T07:30"], dtype="datetime64[m]")
    ok = [0.1, 0.2]
    kwargs = {"site_lon": 7.744, "site_lat": 55.65}
    with pytest.raises(InputError, match=r"time\[1\] = 2018-11-21T07:30.* not on a whole hour"):
        window_grid(time, bow_heave_site=ok, msi_max_out=ok, msi_max_in=ok, **kwargs)
    hourly = time.astype("datetime64[h]")
    with pytest.raises(InputError, match="'msi_max_in' has shape"):
        window_grid(hourly, bow_heave_site=ok, msi_max_out=ok, msi_max_in=[1.0], **kwargs)
    with pytest.raises(InputError, match=r"'msi_max_out'\[0\] = 120.0"):
        window_grid(hourly, bow_heave_site=ok, msi_max_out=[120, 1], msi_max_in=ok, **kwargs)
    with pytest.raises(InputError, match="appears 2 times"):
        window_grid(hourly[[0, 0]], bow_heave_site=ok, msi_max_out=ok, msi_max_in=ok, **kwargs)
    with pytest.raises(InputError, match="hours"):
        window_grid(hourly, bow_heave_site=ok, msi_max_out=ok, msi_max_in=ok, hours=[24],
                    **kwargs)


def test_the_grid_keeps_only_the_hours_trips_depart():
    """A grid of the working day 6–20 h cut to departures at 6, 9 and 12 h: those three
    columns, in words "06:00, 09:00, 12:00"; a span of every hour reads "06:00–12:00"; no
    departure inside the working day leaves the grid whole."""
    from owm_panel.windows import departure_columns, departure_hours_of, departure_span

    hours = np.arange(6, 21)
    grid = xr.Dataset({"bow_heave_site": (("date", "hour"), np.zeros((2, hours.size)))},
                      coords={"date": pd.date_range("2018-11-18", periods=2), "hour": hours})
    trips = xr.Dataset({"departure": ("trip", pd.to_datetime(
        ["2018-11-18 06:00", "2018-11-18 09:00", "2018-11-19 12:00", "NaT"]))})
    assert departure_hours_of(trips) == [6, 9, 12]
    cut = departure_columns(grid, departure_hours_of(trips))
    assert cut["hour"].values.tolist() == [6, 9, 12]
    assert departure_span(cut["hour"].values) == "06:00, 09:00, 12:00"
    assert departure_span(range(6, 13)) == "06:00–12:00"
    assert departure_columns(grid, [3, 22])["hour"].size == hours.size
