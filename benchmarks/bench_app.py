"""Benchmark (issue 6): what an app re-run costs on the forecast, with and without the memo of
evaluated states, and what the server's part of a plot update costs.

Run from the project root::

    .venv/bin/python benchmarks/bench_app.py

Server side only (the browser's part is timed by tests/test_app_browser.py). Each case is
timed as the median CPU time of a few repetitions, and printed with its ratio against the
baseline measured in the same process:

- a work-duration step (−0.5 h) after the look-ahead, and a faster last leg: ``state.run_plan``
  with the session's ``StateMemo`` against the same call without it;
- the server's part of a new selected trip and of a new limit in a drawn page
  (:func:`plot_updates`);
- the server's part of each change of the app's latency table in a drawn page
  (:func:`latency_table`: limit, grid click, leg speed, drag, scenario switch, work duration),
  CPU time of the process (the worker threads of runs included) from the change to its
  results shown, median of a few, and its ratio against the first case (a limit change) of
  the same process.
"""

from __future__ import annotations

import asyncio
import statistics
import time

import panel as pn
from bokeh.document import Document

from owm_panel.app import main, state
from owm_panel.app.state import WORK_STEP_H, prefetch_work_durations, run_plan
from owm_panel.scenario import Scenario


def cpu(fn, *, repeat=5):
    """Median CPU time of ``repeat`` calls [s] (and the last result)."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        times.append(time.process_time() - t0)
    return statistics.median(times), out


def reruns(*, repeat=3):
    """Per change: median CPU of the re-run without memo, and of the re-run with a memo that
    holds what the session had before the change (the first run and its look-ahead)."""
    from owm_panel.trips import StateMemo

    sc = Scenario.from_toml(state.DEFAULT_SCENARIO)
    grid = run_plan(sc).grid
    shorter = Scenario.from_dict(sc.to_dict(), base_dir=sc.base_dir)
    shorter.operation_hours = sc.operation_hours - WORK_STEP_H
    faster = Scenario.from_dict(sc.to_dict(), base_dir=sc.base_dir)
    route = [list(p) for p in faster.route_out]
    route[-2][2] += 2.0
    faster.route_out = route
    rows = []
    for label, changed, kept in (("work duration −0.5 h (grid kept)", shorter, grid),
                                 ("last leg +2 kn (grid re-run)", faster, None)):
        plain, _ = cpu(lambda c=changed, g=kept: run_plan(c, grid=g), repeat=repeat)
        times = []
        for _ in range(repeat):
            memo = StateMemo()  # what the session holds before the change
            run_plan(sc, memo=memo)
            prefetch_work_durations(sc, memo)
            t, out = cpu(lambda c=changed, g=kept, m=memo: run_plan(c, grid=g, memo=m),
                         repeat=1)
            times.append(t)
        rows.append((label, plain, statistics.median(times), out.states_evaluated,
                     out.states_found))
    return rows


def drawn_page():
    """A page drawn into a document that is Panel's current one, as in a served session (so
    that the app's ``pn.io.hold`` batches each change as it does there), with the default
    plan's results."""
    doc = Document()
    pn.state.curdoc = doc
    page = main.create_app()
    page.server_doc(doc)
    asyncio.run(page.app_state.run())
    return page.app_state


def plot_updates():
    r"""CPU of the server's part of two updates of a drawn page, through the app's one way of
    updating plots (new columns in the Bokeh figures' ``ColumnDataSource``\ s): a new selected
    trip (the trip plot's five panels and the map's track), and a new MSI sail-out limit (the trips
    re-judged, the window grid and the trip's marks redrawn)."""
    plan = drawn_page()
    trips = [plan.last_run.trips.isel(trip=i) for i in range(plan.last_run.trips.sizes["trip"])]
    k = {"i": 0, "limit": 0}

    def new_trip():
        k["i"] = (k["i"] + 1) % len(trips)
        plan.trip = trips[k["i"]]

    def new_limit():
        k["limit"] += 1
        plan.scenario.msi_sail_out_limit = (12.0, 16.0)[k["limit"] % 2]

    trip, _ = cpu(new_trip, repeat=9)
    limit, _ = cpu(new_limit, repeat=9)
    return trip, limit


def latency_table(*, repeat=5):
    """CPU time of each change of the app's latency table in a drawn page (server side:
    the state change, the run when it needs one, and the plots' updates) [s]."""
    plan = drawn_page()
    sc = plan.scenario
    k = {"n": 0}

    def flip():
        k["n"] += 1
        return k["n"] % 2

    def limit():
        sc.msi_sail_out_limit = (12.0, 16.0)[flip()]

    def click():
        plan.select_cell(flip() + 1, int(plan.grid["hour"].values[1]))

    def leg_speed():
        route = [list(p) for p in sc.route_out]
        route[-2][2] += (1.0, -1.0)[flip()]
        plan.set_route(route)
        asyncio.run(plan.run())

    def drag():
        lon = [p[0] for p in sc.route_out]
        lat = [p[1] for p in sc.route_out]
        lat[1] += (0.01, -0.01)[flip()]
        plan.move_waypoints(lon, lat)
        asyncio.run(plan.run())

    def work():
        sc.operation_hours += (WORK_STEP_H, -WORK_STEP_H)[flip()]
        asyncio.run(plan.run())

    files = [f for f in plan.param.scenario_file.objects.values() if "route_choice" not in str(f)
             and ("forecast" in str(f) or str(f).endswith("horns_rev3_hindcast.toml"))]

    def switch():
        plan.scenario_file = files[flip()]
        asyncio.run(plan.run())

    rows = []
    for label, fn in (("MSI limit change", limit), ("grid click (new trip)", click),
                      ("leg speed +1 kn (re-run)", leg_speed), ("waypoint drag (re-run)", drag),
                      ("work duration ±0.5 h", work), ("scenario switch (cached runs)", switch)):
        if fn is switch and len(files) < 2:
            continue
        fn()  # the first of each: caches of that kind of change
        rows.append((label, cpu(fn, repeat=repeat)[0]))
    return rows


def main_():
    print("app re-runs on the forecast (CPU, median of 3):")
    print(f"{'change':34s} {'no memo [s]':>11s} {'memo [s]':>9s} {'ratio':>6s}  states new/found")
    for label, plain, memo_s, new, found in reruns():
        print(f"{label:34s} {plain:11.3f} {memo_s:9.3f} {plain / memo_s:6.1f}  {new:,}/{found:,}")
    trip, limit = plot_updates()
    print("updates of a drawn page, server side (CPU, median of 9):")
    print(f"  a new selected trip {trip:.3f} s; a new MSI sail-out limit {limit:.3f} s")
    rows = latency_table()
    base = rows[0][1]
    print("latency table, server side (CPU, median of 5; ratio to the limit change):")
    for label, t in rows:
        print(f"  {label:34s} {1000 * t:8.0f} ms {t / base:6.2f}")


if __name__ == "__main__":
    main_()
