"""The app's session model without a browser: criteria, runs, selection, files and uploads.

The plan is the shipped Horns Rev 3 forecast (metocean and bathymetry read from sample_data/ by
absolute path) with the analytic test vessel written into a temporary data folder, so that the
expected values below are recomputed here from the trips' own steps, independently of
``windows.apply_criteria``.
"""

import asyncio
import concurrent.futures
import datetime as dt
import io
import itertools
import os
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from app_fixtures import phase_max
from pyproj import Geod
from rao_fixtures import write_analytic_rao

from owm_panel.app.state import (
    DEFAULT_SCENARIO,
    MAX_UPLOAD_BYTES,
    SAMPLE_DIR,
    DataFolder,
    PlanState,
)
from owm_panel.constants import KNOT
from owm_panel.errors import DataFileError, ScenarioError
from owm_panel.scenario import Scenario, load_inputs, load_results, make_engine, run_routes
from owm_panel.scenario import run as run_scenario

FORECAST = tomllib.loads(DEFAULT_SCENARIO.read_text(encoding="utf-8"))


def plan_text(**changes) -> str:
    """The forecast sample's TOML with the analytic vessel and absolute sample paths."""
    import tomli_w

    raw = tomllib.loads(DEFAULT_SCENARIO.read_text(encoding="utf-8"))
    raw["name"] = "app test plan"
    raw["data"]["metocean"] = [str(SAMPLE_DIR / "horns_rev3_forecast.nc")]
    raw["data"]["bathymetry"] = str(SAMPLE_DIR / "horns_rev3_bathymetry.nc")
    raw["data"]["vessel"] = "vessel.nc"
    for key, value in changes.items():
        section, name = key.split("__")
        raw[section][name] = value
    return tomli_w.dumps(raw)


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("app_data")
    write_analytic_rao(root / "vessel.nc")
    (root / "plan.toml").write_text(plan_text(), encoding="utf-8")
    return root


def run(state) -> bool:
    """Run the session's plan to completion (on a fresh loop in another thread: a browser test
    of the same pytest process may already run a loop in this one)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, state.run()).result()


@pytest.fixture
def state(data_dir):
    st = PlanState(data_dir=data_dir, scenario_path=data_dir / "plan.toml")
    assert st.error == ""
    assert run(st), st.error
    return st


def expected_feasible(trips, *, out, bow, back):
    return ((phase_max(trips, "msi", 0) <= out) & (phase_max(trips, "bow_heave", 1) <= bow)
            & (phase_max(trips, "msi", 2) <= back))


def test_default_opens_the_forecast_sample_with_the_demo_ctv():
    st = PlanState()
    assert st.error == ""
    assert Path(st.scenario_file) == DEFAULT_SCENARIO.resolve()
    assert st.scenario.title == FORECAST["name"]
    assert Path(st.vessel_file) == (SAMPLE_DIR / FORECAST["data"]["vessel"]).resolve()
    assert st.scenario.msi_measure == "seed"  # the sample reproduces the paper's thresholds
    assert st.stale and st.evaluated is None
    labels = st.param.scenario_file.names
    assert "samples/horns_rev3_hindcast.toml" in labels


def test_limit_change_flips_the_expected_trips_without_physics(state):
    trips = state.last_run.trips
    run_before = state.last_run
    np.testing.assert_array_equal(state.evaluated["feasible"].values,
                                  expected_feasible(trips, out=25.0, bow=0.6, back=50.0))
    # Enough rungs for the analytic body's bow heave, then an MSI limit between two trips'
    # sail-out maxima: the trips above it must flip, the others stay.
    bow = 0.2 * (12 - 1)
    assert phase_max(trips, "bow_heave", 1).max() < bow
    state.scenario.rungs = 12
    before = state.evaluated["feasible"].values.copy()
    np.testing.assert_array_equal(before, expected_feasible(trips, out=25.0, bow=bow,
                                                            back=50.0))
    out = phase_max(trips, "msi", 0)
    values = np.unique(np.round(out[before], 6))
    limit = float((values[len(values) // 2 - 1] + values[len(values) // 2]) / 2)
    state.scenario.msi_sail_out_limit = limit
    after = state.evaluated["feasible"].values
    np.testing.assert_array_equal(after, expected_feasible(trips, out=limit, bow=bow,
                                                           back=50.0))
    flipped = before & ~after
    assert flipped.any() and after.any()
    assert (out[flipped] > limit).all()
    assert state.last_run is run_before and not state.stale  # no physics re-run
    assert state.grid.attrs["msi_sail_out_limit"] == limit
    np.testing.assert_array_equal(state.grid["ok_msi_max_out"].values,
                                  state.grid["msi_max_out"].values <= limit)
    i = int(np.nonzero(flipped)[0][0])
    state.selected_trip = i
    assert state.verdict["failure"] == "sail-out MSI"
    assert state.verdict["why"].startswith("sail-out MSI") and " exceeds " in state.verdict["why"]
    assert state.verdict["limits"][0] == limit


def test_rung_count_sets_the_bow_heave_limit(state):
    # The seed's ladder: 4 rungs at 0.20 m → (4 − 1) × 0.20 = 0.60 m (its Table 2).
    assert "= 0.60 m" in state.bow_heave_limit_text()
    trips = state.last_run.trips
    state.scenario.rungs = 5
    assert "(5 − 1) × 0.20 m = 0.80 m" in state.bow_heave_limit_text()
    assert state.evaluated.attrs["bow_heave_limit"] == pytest.approx(0.80)
    np.testing.assert_array_equal(state.evaluated["feasible"].values,
                                  expected_feasible(trips, out=25.0, bow=0.80, back=50.0))
    np.testing.assert_array_equal(state.grid["ok_bow_heave_site"].values,
                                  state.grid["bow_heave_site"].values <= 0.80)
    state.scenario.rung_spacing = 0.10
    assert state.evaluated.attrs["bow_heave_limit"] == pytest.approx(0.40)


def test_route_edit_marks_physics_stale_and_a_rerun_changes_results(state):
    first = state.last_run
    generation = state.generation
    table = state.route_table()
    lon, lat = table["lon"].to_numpy(), table["lat"].to_numpy()
    lon[4], lat[4] = 8.23, 55.42  # the turn off the channel, moved south-west
    assert state.move_waypoints(lon, lat)
    assert state.stale and state.generation == generation + 1
    assert state.last_run is first  # nothing re-run yet
    assert run(state)
    assert not state.stale and state.last_run is not first
    # The sail-out takes the new geodesic legs at their speeds (pyproj, independently).
    pts = np.asarray(state.scenario.route_out)
    _, _, dist = Geod(ellps="WGS84").inv(pts[:-1, 0], pts[:-1, 1], pts[1:, 0], pts[1:, 1])
    assert state.last_run.trips.attrs["sail_out_s"] == pytest.approx(
        np.sum(dist / (pts[:-1, 2] * KNOT)), rel=1e-9)
    assert state.last_run.trips.attrs["sail_out_s"] > first.trips.attrs["sail_out_s"]
    assert not np.allclose(state.evaluated["msi_max_sail_out"].values,
                           first.trips["msi_max_sail_out"].values)
    assert state.last_run.grid is not first.grid  # the route changes the window grid


def test_work_duration_rerun_keeps_the_window_grid(state):
    grid, shown = state.last_run.grid, state.grid
    state.scenario.operation_hours = 5.0
    assert state.stale
    assert run(state)
    assert state.last_run.grid is grid  # Figure 10 does not depend on the work duration
    assert state.grid is shown  # nor do its judged cells: the grid view is not sent anything
    state.scenario.msi_sail_out_limit = 10.0
    assert state.grid is not shown and state.grid.attrs["msi_sail_out_limit"] == 10.0
    trips = state.last_run.trips
    at_site = (trips["phase"].values[0] == 1).sum() - 1
    assert at_site * state.scenario.time_step_s == pytest.approx(5 * 3600.0, abs=60.0)


def test_selection_from_the_grid_and_vessel_position(state):
    assert state.select_cell(1, 8)  # second day, 08:00
    assert pd.Timestamp(state.verdict["departure"]) == pd.Timestamp("2018-11-19 08:00")
    trip = state.trip
    k = 40
    lon, lat = state.vessel_at(trip["time"].values[k])
    assert (lon, lat) == pytest.approx((float(trip["lon"][k]), float(trip["lat"][k])))
    assert state.vessel_at(np.datetime64("2018-11-01T00:00")) is None
    assert not state.select_cell(1, 15)  # no departure at 15:00 in the plan
    assert "no trip departs at 2018-11-19 15:00" in state.status
    assert pd.Timestamp(state.verdict["departure"]) == pd.Timestamp("2018-11-19 08:00")


def test_path_traversal_and_outside_files_are_refused(state, data_dir, tmp_path):
    outside = tmp_path / "secret.toml"
    outside.write_text(plan_text(), encoding="utf-8")
    title = state.scenario.title
    for name in ("../../etc/passwd", str(outside), f"{data_dir}/../{outside.name}"):
        assert not state.load_scenario(name)
        assert "outside the data folder" in state.error and "\n" not in state.error
    link = data_dir / "link.toml"
    if link.is_symlink() or link.exists():
        link.unlink()
    os.symlink(outside, link)
    try:
        assert not state.load_scenario("link.toml")  # a symlink cannot lead outside either
        assert "outside the data folder" in state.error
        assert "data/link.toml" not in state.param.scenario_file.names
    finally:
        link.unlink()
    state.vessel_file = "/etc/hostname"
    assert "outside the data folder" in state.error
    assert Path(state.scenario.path(state.scenario.vessel)).resolve() == data_dir / "vessel.nc"
    upload = plan_text().replace('vessel = "vessel.nc"', 'vessel = "../../../etc/hostname"')
    assert not state.load_upload("plan.toml", upload.encode())
    assert "outside the data folder" in state.error and "'data.vessel'" in state.error
    assert state.scenario.title == title and state.evaluated is not None
    with pytest.raises(DataFileError, match="outside the data folder"):
        DataFolder(data_dir).resolve("../x.nc")


@pytest.mark.parametrize(("name", "data", "match"), [
    ("plan.toml", b"[data\nmetocean = 1", "not valid TOML"),
    ("plan.toml", b"\x80\x04\x95pickle", "not UTF-8 text"),
    ("plan.pkl", b"name = 'x'", "not a .toml file"),
    ("plan.toml", b"#" * (MAX_UPLOAD_BYTES + 1), f"at most {MAX_UPLOAD_BYTES} bytes"),
    ("plan.toml", b"[criteria]\nmsi_sail_ot = 25.0\n", "unknown key 'criteria.msi_sail_ot'"),
])
def test_bad_upload_is_reported_and_the_session_keeps_working(state, name, data, match):
    title = state.scenario.title
    evaluated = state.evaluated
    assert not state.load_upload(name, data)
    assert match in state.error and "\n" not in state.error
    assert state.scenario.title == title and state.evaluated is evaluated
    state.scenario.msi_sail_out_limit = 20.0  # still live
    assert state.evaluated.attrs["msi_sail_out_limit"] == 20.0


def test_upload_resolves_relative_files_in_the_data_folder(state, data_dir):
    text = plan_text(route__back_speed_kn=24.0)
    assert state.load_upload("my plan.toml", text.encode("utf-8")), state.error
    assert state.scenario.back_speed_kn == 24.0
    assert Path(state.scenario.base_dir) == data_dir.resolve()
    assert state.scenario_file == "upload: my plan.toml"
    assert state.stale and state.evaluated is None
    assert run(state), state.error
    assert state.last_run.trips.sizes["trip"] == 35


def test_a_failed_run_keeps_the_previous_results(state, data_dir):
    evaluated = state.evaluated
    state.scenario.vessel = str(data_dir / "missing.nc")
    assert not run(state)
    assert "missing.nc" in state.error and "does not exist" in state.error
    assert state.evaluated is evaluated and state.stale


def test_exports_follow_the_live_criteria(state, tmp_path):
    state.scenario.msi_sail_out_limit = 15.0
    table = pd.read_csv(io.BytesIO(state.windows_csv()))
    assert len(table) == 35
    counts = table["verdict"].value_counts()
    feasible = state.evaluated["feasible"].values
    assert counts.get("feasible", 0) == feasible.sum()
    assert set(table.columns) >= {"departure [UTC]", "msi_max_sail_out [%]",
                                  "bow_heave_max_operation [m]", "why"}
    path = tmp_path / "r.nc"
    path.write_bytes(state.results_netcdf())
    trips, grid = load_results(path)
    np.testing.assert_array_equal(trips["feasible"].values, feasible)
    assert trips.attrs["msi_sail_out_limit"] == 15.0
    assert Scenario.from_dict(tomllib.loads(trips.attrs["scenario"])).msi_sail_out_limit == 15.0
    assert grid.attrs["msi_sail_out_limit"] == 15.0
    rows = pd.read_csv(io.BytesIO(state.grid_csv()))
    assert len(rows) == grid.sizes["date"] * grid.sizes["hour"]


def test_ensemble_members_give_a_probability_of_success(state):
    state.scenario.ensemble_members = 3
    assert run(state), state.error
    trips = state.last_run.trips
    assert trips.sizes["member"] == 3
    prob = state.comparison["probability"]
    assert prob is not None and int(prob.attrs["n_members"]) == 3
    per_member = np.stack([expected_feasible(trips.isel(member=m), out=25.0, bow=0.6,
                                             back=50.0) for m in range(3)])
    np.testing.assert_allclose(prob["probability_of_success"].values, per_member.mean(axis=0))
    state.scenario.msi_sail_out_limit = 12.0  # live, per member
    per_member = np.stack([expected_feasible(trips.isel(member=m), out=12.0, bow=0.6,
                                             back=50.0) for m in range(3)])
    np.testing.assert_allclose(state.comparison["probability"]["probability_of_success"],
                               per_member.mean(axis=0))
    assert "members" in state.verdict["why"]


def test_ensemble_comparison_draws_and_the_look_ahead_finds_the_members(state):
    """Issue 23: with members, the comparison view's probability plot draws one point per
    departure at the departure times (HoloViews raised DataError on the per-member times), and
    the look-ahead of work durations evaluates the members' states (it failed with a shape
    mismatch), so that the next step of the work-duration box evaluates no state."""
    from owm_panel.app import plots
    from owm_panel.app.state import prefetch_work_durations, state_memo

    state.scenario.ensemble_members = 3
    assert run(state), state.error
    prob = state.comparison["probability"]
    fig = plots.probability_plot(prob)
    xs = [r.data_source.data["departure"] for r in fig.renderers if "departure"
          in r.data_source.data]
    np.testing.assert_array_equal(xs[0], state.evaluated["departure"].values)
    snap = state.snapshot()
    prefetch_work_durations(snap, state_memo(snap))
    state.scenario.operation_hours -= 0.5
    assert run(state), state.error
    assert state.last_run.states_evaluated == 0 and state.last_run.states_found > 0


def test_the_calibrated_hs_pair_and_the_monthly_bars_count_the_same_trips():
    """Issue 23: the calibration text's Hs success rate is the Figure-12 bars' Hs rate (one
    month on the forecast sample with the demo CTV): both count the trips whose own Hs
    maxima are at or below the calibrated pair, judged here on the raw maxima (they were 54 %
    and 51.4 %, one trip of 35: the calibration rounded Hs to the nearest millimetre)."""
    state = PlanState()
    assert run(state), state.error
    cur, monthly = state.comparison["current"], state.comparison["monthly"]
    tm = state.last_run.trip_maxima
    known = ~(tm["unknown_sail_out"] | tm["unknown_operation"]).values
    go = ((tm["hs_max_sail_out"].values <= float(cur["hs_sail_out_limit"]))
          & (tm["hs_max_operation"].values <= float(cur["hs_site_limit"])) & known)
    assert float(cur["success_rate_hs"]) == pytest.approx(go.sum() / known.sum(), abs=1e-12)
    n = monthly["n_known"].values
    assert float((monthly["success_rate_hs"] * n).sum() / n.sum()) == pytest.approx(
        go.sum() / known.sum(), abs=1e-12)


def test_the_go_no_go_of_each_day_counts_its_feasible_departures(state):
    """Issue 23: one line a day, "Sun 18 Nov: go 06:00–08:00, 3 of 7 departures", the counts
    and times recomputed here from the trips' own steps under the plan's limits."""
    trips = state.last_run.trips
    ok = expected_feasible(trips, out=25.0, bow=0.6, back=50.0)
    dep = pd.DatetimeIndex(trips["departure"].values)
    lines = state.go_no_go().split("  \n")
    days = dep.normalize().unique()
    assert len(lines) == len(days)
    for line, day in zip(lines, days, strict=True):
        mine = dep.normalize() == day
        assert line.startswith(f"**{day:%a %d %b}**: ")
        assert line.endswith(f"{int(ok[mine].sum())} of {int(mine.sum())} departures")
        assert ("no-go" in line) == (not ok[mine].any())
        if ok[mine].any():
            assert f"go {dep[mine & ok][0]:%H:%M}" in line  # the first go departure


def test_local_time_is_shown_beside_utc_in_the_day_lines_and_the_trip_title(state):
    """Issue 23: the site's local time (Esbjerg's port: Denmark, CET in November) beside each
    UTC time of the day lines and of the trip title, converted here with pandas."""
    from owm_panel.app.views import TripView

    def local(t):
        return pd.Timestamp(t).tz_localize("UTC").tz_convert("Europe/Copenhagen")

    dep = pd.Timestamp(state.verdict["departure"])
    assert (f"Trip departing {dep:%a %d %b %Y %H:%M} UTC ({local(dep):%H:%M} CET) — "
            in TripView._title(state.verdict))
    trips = state.last_run.trips
    ok = expected_feasible(trips, out=25.0, bow=0.6, back=50.0)
    days = pd.DatetimeIndex(trips["departure"].values)
    for line, day in zip(state.go_no_go().split("  \n"), days.normalize().unique(),
                         strict=True):
        go = days[(days.normalize() == day) & ok]
        if go.size:
            assert f"go {go[0]:%H:%M}" in line and f"UTC ({local(go[0]):%H:%M}" in line


def test_every_failing_criterion_is_listed_with_its_margin(state):
    """Issue 23: a trip that breaks more than one limit names each, with its margin, in the
    verdict and the "why" (recomputed here from the trips' own steps)."""
    trips = state.last_run.trips
    out_msi, bow = phase_max(trips, "msi", 0), phase_max(trips, "bow_heave", 1)
    state.scenario.msi_sail_out_limit = 5.0  # most trips now break the sail-out limit too
    both = np.nonzero((out_msi > 5.0) & (bow > 0.6))[0]
    assert both.size, "no trip breaks both limits on this plan"
    i = int(both[0])
    state.selected_trip = i
    failing = state.verdict["failing"]
    assert failing[0] == (f"sail-out MSI {out_msi[i]:.0f} % > 5 % (+{out_msi[i] - 5.0:.0f} %)")
    assert failing[1] == (f"bow heave at the turbine {bow[i]:.2f} m > 0.60 m "
                          f"(+{bow[i] - 0.6:.2f} m)")
    assert all(f in state.verdict["why"] for f in failing)


def test_a_job_too_long_for_the_time_at_sea_is_refused_in_words(state):
    """Issue 23: a 6.5 h job on the forecast route is refused in the planner's words, with
    the trip's length from the route's own legs (geodesic lengths / leg speeds), and the
    results are marked stale until the plan is back within the time at sea."""
    geod = Geod(ellps="WGS84")
    out, back = state.scenario.routes()
    legs = np.array(state.scenario.route_out, dtype=float)
    sail_out = sum(geod.inv(a[0], a[1], b[0], b[1])[2] / (a[2] * KNOT)
                   for a, b in itertools.pairwise(legs)) / 3600.0
    np.testing.assert_allclose(out.duration / 3600.0, sail_out, rtol=1e-3)
    total = sail_out + back.duration / 3600.0 + 6.5
    state.scenario.operation_hours = 6.5
    assert not run(state)
    assert state.stale and state.refusal["where"] == "schedule"
    assert state.refusal["text"].startswith(
        f"a 6.5 h job makes the trip {total:.1f} h, over the 9 h at sea")
    assert "schedule." not in state.error  # no TOML keys
    state.scenario.operation_hours = 3.0
    assert run(state) and not state.stale and state.refusal == {}


def test_a_route_too_long_for_the_time_at_sea_is_refused_and_kept(state):
    """Issue 23: a waypoint dragged so far that the trip exceeds the time at sea is refused
    before it is planned: the route stays the planned one and the refusal says why."""
    before = [list(p) for p in state.scenario.route_out]
    lon, lat = [p[0] for p in before], [p[1] for p in before]
    lon[1] -= 1.0  # about 63 km west, out and back at 8 kn
    assert not state.move_waypoints(lon, lat)
    assert state.scenario.route_out == before
    assert state.refusal["where"] == "route"
    assert state.refusal["text"].startswith("this route makes the trip")
    assert "over the 9 h at sea" in state.refusal["text"]


def test_a_run_reports_progress_and_leaves_the_event_loop_free(state):
    state.scenario.time_step_s = 90.0  # a plan no session has run: no cached results
    seen, ticks = [], []
    state.param.watch(lambda e: seen.append(e.new), ["progress"])

    async def main():
        async def ticker():
            while True:
                ticks.append(state.running)
                await asyncio.sleep(0.005)

        task = asyncio.create_task(ticker())
        ok = await state.run()
        task.cancel()
        return ok

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        assert pool.submit(asyncio.run, main()).result(), state.error
    assert seen[-1] == 100 and seen == sorted(seen) and len(set(seen)) >= 3
    assert sum(ticks) >= 5  # the loop kept running while the worker thread simulated
    assert not state.running


# --- issue 10: speed adaptation, route choice, validation --------------------------------------
def finish(coro):
    """Await one of the session's coroutines to completion (see :func:`run`)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def reference(state, **values) -> Scenario:
    """The session's current plan as a fresh Scenario, with ``values`` changed."""
    sc = Scenario.from_dict(state.scenario.to_dict(), base_dir=state.scenario.base_dir)
    sc.param.update(**values)
    return sc


def test_speed_adaptation_reruns_the_trips_and_compares_with_the_planned_speeds(state):
    from owm_panel.app.state import AdaptationState

    state.scenario.end = state.scenario.start + dt.timedelta(days=1)  # two days: CI time
    assert run(state), state.error
    planned_feasible = state.evaluated["feasible"].values.copy()
    plain = state.last_run.trips  # the run path at the planned speeds
    planned_grid = state.last_run.grid
    ad = AdaptationState(state)
    assert not ad.enabled and ad.summary == {}
    target = float(np.median(state.evaluated["msi_max_sail_out"].values))  # binds on half
    ad.param.update(enabled=True, measure="msi", target=target, floor_kn=10.0,
                    phases=["sail-out"])
    assert state.scenario.adapt_target == "none"  # nothing changes before Apply
    assert finish(ad.apply()), state.error
    sc = state.scenario
    assert (sc.adapt_target, sc.adapt_limit, sc.adapt_floor_kn, sc.adapt_phases) == (
        "msi", target, 10.0, ["sail-out"])
    # the core, same adapt_* settings
    adapted = run_scenario(reference(state), window_grid=False).trips
    assert np.isfinite(adapted["time_at_sea"].values).all()  # padded trips too
    np.testing.assert_array_equal(state.evaluated["feasible"].values, adapted["feasible"].values)
    s = ad.summary
    assert s["success"] == pytest.approx((adapted["feasible"].values.mean(), expected_feasible(
        plain, out=25.0, bow=0.6, back=50.0).mean()))
    assert s["sail_out"] == pytest.approx((adapted["feasible_sail_out"].values.mean(),
                                           plain["feasible_sail_out"].values.mean()))
    extra = 60 * (adapted["time_at_sea"].values - plain["time_at_sea"].values)
    assert (s["extra_mean_min"], s["extra_max_min"]) == pytest.approx((extra.mean(), extra.max()))
    assert s["extra_max_min"] > 5.0 and s["over_time"] == int(
        adapted["over_time_at_sea"].values.sum())
    # the selected trip sails the adapted speeds
    sog, plan = state.trip["speed_over_ground"].values, state.trip["planned_speed"].values
    assert np.all(sog[np.isfinite(plan)] <= plan[np.isfinite(plan)] + 1e-9)
    # the window grid's transits are sailed under the rule: at a departure hour its sail-out
    # value is that of the adapted trip leaving then
    grid = state.grid
    i = 3
    dep = pd.Timestamp(adapted["departure"].values[i])
    cell = grid["msi_max_out"].sel(date=dep.normalize(), hour=dep.hour)
    assert float(cell) == pytest.approx(float(adapted["msi_max_sail_out"].values[i]), rel=1e-9)
    changed = grid["msi_max_out"].values != planned_grid["msi_max_out"].values
    assert changed.any() and (grid["msi_max_in"].values == planned_grid["msi_max_in"].values).all()
    np.testing.assert_array_equal(grid["bow_heave_site"].values,
                                  planned_grid["bow_heave_site"].values)
    # off again: the planned trips, no comparison
    ad.enabled = False
    assert finish(ad.apply()), state.error
    assert state.scenario.adapt_target == "none" and ad.summary == {}
    np.testing.assert_array_equal(state.evaluated["feasible"].values, planned_feasible)


def test_route_choice_counts_and_gain_come_from_compare_route_choice(state):
    import ast

    from owm_panel import compare
    from owm_panel.app.state import RouteChoiceState

    routes = RouteChoiceState(state)
    assert not routes.available
    assert not finish(routes.run()) and "no alternative routes" in routes.note
    out = [list(p) for p in state.scenario.route_out]
    west = [*out[:-1], [out[-1][0], out[-2][1], 21.0], out[-1]]  # west, then north
    state.scenario.param.update(route_alternatives=[west], max_time_at_sea_hours=10.0)
    assert routes.available
    assert finish(routes.run()), routes.error
    expected = compare.route_choice(run_routes(reference(state)))
    counts = ast.literal_eval(expected.attrs["counts"])
    assert routes.counts() == counts and sum(counts.values()) > 0
    assert routes.gain() == pytest.approx(expected.attrs["success_rate_choice"]
                                          - expected.attrs["success_rate_fixed"])
    table = routes.table()
    assert list(table["route"]) == [r or "none fits" for r in expected["route"].values]
    np.testing.assert_array_equal(table["feasible"], expected["feasible"].values)
    state.scenario.msi_sail_out_limit = 20.0  # the plan changed: the choice is dropped
    assert routes.result is None and "again" in routes.note


def test_validation_of_a_synthetic_log_matches_compare_windows(state, data_dir, tmp_path):
    from app_fixtures import write_log_csv

    from owm_panel import validation, vessel
    from owm_panel.app.state import MAX_LOG_BYTES, ValidationState

    rao = vessel.read_rao(data_dir / "vessel.nc")
    log = validation.synthetic_log(rao, hs=[1.2], tp=[5.5], beta=[160.0], speed=0.0,
                                   depth=20.0, duration_s=3 * 1200.0, rng=np.random.default_rng(3),
                                   start="2018-11-21T07:00", lon=7.744, lat=55.65, course=20.0)
    path = write_log_csv(log, tmp_path / "ctv.csv")
    va = ValidationState(state)
    assert finish(va.load("ctv.csv", path.read_bytes())), va.error
    # the same log through the core API, as owm-panel validate does it
    sc = state.scenario
    met, bathy, r = load_inputs(sc)
    stats = validation.window_statistics(validation.read_motion_log(path), window="20min",
                                         bow_point=tuple(r.attrs["bow_point"][:2]),
                                         measure=sc.msi_measure)
    pred = validation.predict_windows(stats, met, bathy, make_engine(sc, r),
                                      measure=sc.msi_measure, msi_channel=sc.msi_point)

    def expected(msi, bow):
        return validation.compare_windows(stats, pred, msi_limit=msi, bow_heave_limit=bow)

    got = va.result["comparison"]
    want = expected(25.0, 0.6)
    assert va.result["stats"].sizes["window"] == 3 and va.log_name == "ctv.csv"
    for q in ("bow_heave", "msi", "heave"):
        assert got[q] == pytest.approx(want[q], nan_ok=True)
    assert got["decisions"] == pytest.approx(want["decisions"])
    state.scenario.msi_sail_out_limit = 5.0  # go/no-go follows the live limits
    assert va.result["comparison"]["decisions"] == pytest.approx(expected(5.0, 0.6)["decisions"])
    before = va.result
    for name, data, match in [
        ("ctv.csv", b"time,lon,lat\n2018-11-21T07:00,8,55\n", "has no column 'heave_m'"),
        ("ctv.pkl", b"\x80\x04\x95", "expected a text log"),
        ("ctv.csv", b"\xff\xfe\x00t", "not UTF-8 text"),
        ("ctv.csv", b"#" * (MAX_LOG_BYTES + 1), f"at most {MAX_LOG_BYTES} bytes"),
        ("ctv.csv", path.read_bytes().replace(b"2018-11-21", b"2017-11-21"),
         "outside the metocean data"),
        # issue 21: no records, a bad heading cell, a log of NaNs
        ("ctv.csv", b"time,lon,lat,heave_m,roll_deg,pitch_deg\n", "has a header but no records"),
        ("ctv.csv", b"time,lon,lat,heave_m,roll_deg,pitch_deg,heading_deg\n"
                    b"2018-11-21T07:00:00,7.744,55.65,0,0,0,north\n", "heading_deg = 'north'"),
        ("ctv.csv", b"time,lon,lat,heave_m,roll_deg,pitch_deg\n"
                    b"2018-11-21T07:00:00,7.744,55.65,nan,nan,nan\n", "heave_m = nan; expected"),
    ]:
        assert not finish(va.load(name, data))
        assert match in va.error and "\n" not in va.error
        assert va.result is before  # the previous comparison stays
    assert not state.running and state.error == ""


def test_a_route_or_work_change_evaluates_only_the_states_it_changes(state):
    """Issue 6: a speed change of the last leg evaluates only the states from that leg on; after
    the look-ahead, a step of the work-duration box evaluates no state; the results are those
    of a run without memo."""
    from owm_panel.app.state import WORK_STEP_H, clear_shared_caches, run_plan

    clear_shared_caches()  # simulated here, not taken from another test's identical run
    assert run(state), state.error  # the run ends with its look-ahead
    state.scenario.operation_hours = state.scenario.operation_hours - WORK_STEP_H
    busy = []
    watcher = state.param.watch(lambda e: busy.append(e.new), ["running"])
    assert run(state), state.error
    state.param.unwatch(watcher)
    assert busy == []  # every state held: shown at once, no worker thread, no progress bar
    out = state.last_run
    assert out.states_evaluated == 0 and out.states_found > 0
    assert "0 of" in state.status and "states new" in state.status
    plain = run_plan(state.snapshot(), grid=out.grid)
    np.testing.assert_allclose(out.trips["msi"].values, plain.trips["msi"].values, rtol=1e-12,
                               equal_nan=True)
    np.testing.assert_array_equal(out.trips["feasible"].values, plain.trips["feasible"].values)

    route = [list(p) for p in state.scenario.route_out]
    route[-2][2] += 2.0  # the last leg, faster
    state.scenario.route_out = route
    assert run(state), state.error
    out = state.last_run
    sail_out = out.trips["phase"].values == 0
    tau = (out.trips["time"] - out.trips["departure"]).values / np.timedelta64(1, "s")
    first_legs = sail_out & (tau < state.scenario.routes()[0].leg_durations[:-1].sum())
    assert 0 < out.states_evaluated
    assert out.states_found >= np.unique(out.trips["time"].values[first_legs]).size
    plain = run_plan(state.snapshot())
    np.testing.assert_allclose(out.trips["bow_heave"].values, plain.trips["bow_heave"].values,
                               rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(out.grid["msi_max_out"].values, plain.grid["msi_max_out"].values,
                               rtol=1e-12, equal_nan=True)


def test_listing_a_data_folder_probes_every_netcdf_header(tmp_path):
    """Listing a data folder checks every NetCDF-4 header in a child process (a corrupt one
    would crash the server) before any file is opened: each listed file has its probe result
    in this process."""
    import xarray as xr

    from owm_panel import netcdf as probe

    met = xr.open_dataset(SAMPLE_DIR / "horns_rev3_forecast.nc").isel(time=slice(0, 3)).load()
    for i in range(12):
        met.to_netcdf(tmp_path / f"met_{i:02d}.nc", format="NETCDF4")
    xr.open_dataset(SAMPLE_DIR / "horns_rev3_bathymetry.nc").load().to_netcdf(
        tmp_path / "depth.nc", format="NETCDF4")
    assert not any(probe.is_probed(p) for p in tmp_path.glob("*.nc"))
    kinds = DataFolder(tmp_path).catalogue()
    ours = {k: sorted(label for label in v if label.startswith("data/")) for k, v in kinds.items()}
    assert ours["metocean"] == [f"data/met_{i:02d}.nc" for i in range(12)]
    assert ours["bathymetry"] == ["data/depth.nc"]
    assert all(probe.is_probed(p) for p in tmp_path.glob("*.nc"))
    # the shipped samples were probed too (they are listed beside the data folder)
    assert all(probe.is_probed(p) for p in SAMPLE_DIR.glob("*.nc"))


def test_a_plan_another_session_is_running_waits_for_that_run(data_dir, monkeypatch):
    """Two sessions opening the same plan at once (the server's warm-up run and the first
    page): one runs it, the other shows the same results without computing them again; a run
    that fails leaves the waiting session to run the plan itself."""
    import threading

    from owm_panel.app.state import clear_shared_caches, shared

    calls, release = [], threading.Event()
    real = shared.run_plan

    def slow(scenario, **kw):
        calls.append(threading.current_thread().name)
        release.wait(30)  # both sessions are in run() before the first one computes
        return real(scenario, **kw)

    monkeypatch.setattr(shared, "run_plan", slow)
    plan = data_dir / "plan.toml"

    async def both():
        a = PlanState(data_dir=data_dir, scenario_path=plan)
        b = PlanState(data_dir=data_dir, scenario_path=plan)
        first = asyncio.create_task(a.run())
        await asyncio.sleep(0.05)
        second = asyncio.create_task(b.run())
        await asyncio.sleep(0.05)
        waiting = b.status
        release.set()
        return a, b, await first, await second, waiting

    clear_shared_caches()
    a, b, ok_a, ok_b, waiting = finish(both())
    assert ok_a and ok_b and a.error == b.error == ""
    assert len(calls) == 1 and waiting == "running… (the same plan, for another session)"
    assert a.last_run is b.last_run  # one run's results, shown by both
    assert a.summary() == b.summary()

    # the run being waited for fails: the waiting session runs the plan itself
    failures = []

    def failing_once(scenario, **kw):
        calls.append("again")
        if not failures:
            failures.append(1)
            release.wait(30)
            raise DataFileError("metocean file 'x.nc': broken; expected an intact file")
        return real(scenario, **kw)

    monkeypatch.setattr(shared, "run_plan", failing_once)
    calls.clear()
    release.clear()
    clear_shared_caches()
    a, b, ok_a, ok_b, waiting = finish(both())
    assert not ok_a and "broken" in a.error
    assert ok_b and b.error == "" and b.last_run is not None and len(calls) == 2


def test_a_server_s_first_page_waits_for_the_warm_up_run_and_opens_with_its_results(
        data_dir, monkeypatch):
    """``owm-panel serve`` simulates its opening plan once in a thread of its own
    (``start_warm_up``, before Panel is imported); a session opening meanwhile waits for that
    run, at most ``wait_s``, and shows its results without computing them again, so that the
    first page is drawn once. A scenario that cannot be opened stops the command at once."""
    import threading

    from owm_panel.app.state import clear_shared_caches, shared, start_warm_up

    calls, release = [], threading.Event()
    real = shared.run_plan

    def slow(scenario, **kw):
        calls.append(threading.current_thread().name)
        release.wait(30)
        return real(scenario, **kw)

    monkeypatch.setattr(shared, "run_plan", slow)
    clear_shared_caches()
    plan = data_dir / "plan.toml"
    done = start_warm_up(plan, data_dir=data_dir)
    assert start_warm_up(plan, data_dir=data_dir) is done  # one warm-up per server

    early = PlanState(data_dir=data_dir, scenario_path=plan)
    assert early.run_cached(wait_s=0.2) is False and not done.done()  # waited, then gave up
    release.set()
    page = PlanState(data_dir=data_dir, scenario_path=plan)
    assert page.run_cached(wait_s=30.0) is True and done.done()
    assert len(calls) == 1  # computed once, by the warm-up
    assert not page.stale and page.error == ""
    expected = run_scenario(Scenario.from_toml(plan)).trips  # the plan run in this test's thread
    np.testing.assert_array_equal(page.last_run.trips["msi"].values, expected["msi"].values)

    bad = data_dir / "broken.toml"
    bad.write_text("[route\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"broken\.toml"):
        start_warm_up(bad, data_dir=data_dir)


def test_uploads_naming_farms_fleets_or_outside_files_are_refused(state, data_dir):
    """Issue 21: 'farm.layout' and 'data.vessels' follow the data-folder rule; a farm or a
    fleet, which the app cannot show in full, is refused with the reason; messages name no
    server path (not the data folder's, not the process's working directory or PID)."""
    import shutil

    shutil.copy(Path(__file__).parent / "data" / "geo" / "wombat_dudgeon_array_layout.csv",
                data_dir / "layout.csv")
    title = state.scenario.title
    refused = [
        (plan_text() + '\n[farm]\nlayout = "/etc/hostname"\n',
         "scenario 'plan.toml': 'farm.layout' '/etc/hostname' lies outside the data folder; "
         "expected a file under the data folder or the shipped samples"),
        (plan_text(data__vessels=["vessel.nc", "../../../etc/hostname"]),
         "scenario 'plan.toml': 'data.vessels' '../../../etc/hostname' lies outside the data "
         "folder; expected a file under the data folder or the shipped samples"),
        (plan_text(data__vessel="/proc/self/cwd/vessel.nc"),
         "scenario 'plan.toml': 'data.vessel' '/proc/self/cwd/vessel.nc' lies outside the data "
         "folder; expected a file under the data folder or the shipped samples"),
        (plan_text() + '\n[farm]\nlayout = "layout.csv"\n',
         "scenario 'plan.toml': 'farm.layout' makes it a farm of turbines; expected a scenario "
         "of one site and one vessel in the app (run farms and fleets with owm-panel run --out, "
         "which gives every site and vessel)"),
        (plan_text(data__vessels=["vessel.nc", "vessel.nc"]),
         "scenario 'plan.toml': 'data.vessels' makes it a fleet of vessels; expected a scenario "
         "of one site and one vessel in the app"),
    ]
    try:
        for text, message in refused:
            assert not state.load_upload("plan.toml", text.encode())
            assert state.error.startswith(message), state.error
            assert os.getcwd() not in state.error and str(data_dir) not in state.error
            assert state.scenario.title == title  # the plan in use stays
    finally:
        (data_dir / "layout.csv").unlink()  # the module's data folder lists no layout
    # a message naming a file of the data folder names it relative to it
    state.fail(DataFileError(f"metocean file '{data_dir / 'sub' / 'x.nc'}' does not exist"))
    assert state.error == "metocean file 'data/sub/x.nc' does not exist"


def test_a_run_that_would_not_fit_is_refused_with_the_estimate(data_dir, monkeypatch):
    """Issue 21: the app estimates a run's memory before it starts (shown while it runs) and
    refuses one above 80 % of the memory available, with the estimate and the ways out."""
    from owm_panel import sizing

    st = PlanState(data_dir=data_dir, scenario_path=data_dir / "plan.toml")
    st.scenario.time_step_s = 37.0  # a plan no other test runs: simulated here, not shared
    seen = []
    watcher = st.param.watch(lambda e: seen.append(e.new), ["status"])
    assert run(st), st.error
    st.param.unwatch(watcher)
    peak = sizing.estimate(st.scenario).peak_text
    assert f"running… (estimated peak memory {peak})" in seen
    st.scenario.time_step_s = 30.0  # a plan not run yet (no results to reuse)
    monkeypatch.setattr(sizing, "available_bytes", lambda: 100 * 2**20)
    assert not run(st)
    assert st.error.startswith("scenario 'app test plan': the run would need about "), st.error
    assert "expected at most 80 MB (80% of the memory available" in st.error
    assert "\n" not in st.error
