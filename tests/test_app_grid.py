"""Issue 23, item 5: the window grid's columns and the calendar of a long plan, without a
browser. The plans are the shipped samples (forecast: 5 days, departures 06–12 UTC in a
working day 06–20; hindcast: 182 days); expected departures are read from the judged trips
here (day, hour), not from the plot builders.
"""

import asyncio
import concurrent.futures

import numpy as np
import pandas as pd
import panel as pn
import pytest

from owm_panel import windows
from owm_panel.app import plots
from owm_panel.app.state import SAMPLE_DIR, PlanState
from owm_panel.app.views import WindowsView


def _run(state) -> bool:
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, state.run()).result()


@pytest.fixture(scope="module")
def forecast():
    st = PlanState(scenario_path=SAMPLE_DIR / "horns_rev3_forecast.toml")
    assert _run(st), st.error
    return st


@pytest.fixture(scope="module")
def hindcast():
    st = PlanState(scenario_path=SAMPLE_DIR / "horns_rev3_hindcast.toml")
    assert _run(st), st.error
    return st


def drawn_cells(view) -> dict:
    """The data of the glyph the view's plot draws its cells with."""
    figure = pn.panel(view).select(pn.pane.Bokeh)[0].object
    sources = [r.data_source.data for r in figure.renderers if "colour" in r.data_source.data]
    assert len(sources) == 1
    return sources[0]


def test_the_grid_shows_only_the_hours_trips_depart(forecast):
    """The forecast's working day runs 06–20 but trips depart 06–12: a cell at 13–20 would
    look like a window no trip can use. The grid's columns are the departure hours."""
    sc = forecast.scenario
    assert sorted(sc.departure_hours) == [6, 7, 8, 9, 10, 11, 12]
    assert forecast.grid["hour"].values.max() == 20  # the working day, as the grid holds it
    cells = drawn_cells(WindowsView(forecast))
    hours = {round(x0 + 0.5) for x0 in cells["x0"]}
    assert hours == {6, 7, 8, 9, 10, 11, 12}
    assert len(cells["x0"]) == 3 * 7 * forecast.grid.sizes["date"]
    legend = pn.panel(WindowsView(forecast)).select(pn.pane.Markdown)
    assert any("departure hours 06:00–12:00" in str(m.object) for m in legend)


def test_a_grid_click_selects_the_trip_departing_at_that_cell(forecast):
    """Clicking the cell of day 1 (19 Nov), 11:00 in the MSI-out block selects the trip that
    departs then; a click at 15:00 (no departure) selects nothing."""
    grid = windows.departure_columns(forecast.grid, forecast.scenario.departure_hours)
    n = grid.sizes["date"]
    y = (2 - 1) * (n + 1) + n - 1 - 1 + 0.5  # block 1 (MSI out), day 1
    cell = plots.grid_cell(grid, 11.2, y)
    assert cell == (1, 11)
    assert forecast.select_cell(*cell)
    dep = forecast.evaluated["departure"].values[forecast.selected_trip]
    assert dep == np.datetime64("2018-11-19T11:00", "ns")
    assert pd.Timestamp(forecast.trip["time"].values[0]) >= pd.Timestamp("2018-11-19 11:00")
    assert plots.grid_cell(grid, 15.0, y) is None


def test_a_season_is_a_calendar_and_a_click_selects_the_days_first_feasible_trip(hindcast):
    """182 days: one cell per day (weeks as rows, Monday first), each counting its feasible
    departures; a click on a day selects its first feasible departure (its first one when
    none is feasible)."""
    ev = hindcast.evaluated
    cells = drawn_cells(WindowsView(hindcast))
    assert len(cells["x0"]) == 182
    dep = pd.DatetimeIndex(ev["departure"].values)
    feasible = ev["feasible"].values.astype(bool)
    monday = pd.Timestamp("2018-10-01")  # a Monday: week 0 starts on the first day
    assert monday.weekday() == 0
    by_date = dict(zip(cells["date"], cells["text"], strict=True))
    for day in (pd.Timestamp("2018-10-17"), pd.Timestamp("2019-01-05")):
        on_day = dep.normalize() == day
        k = int(feasible[on_day].sum())
        assert by_date[day.strftime("%a %d %b %Y")].startswith(f"{k} of {int(on_day.sum())} ")
        week, weekday = (day - monday).days // 7, day.weekday()
        chosen = plots.calendar_departure(ev, weekday + 0.4, -week - 0.6)
        first = dep[on_day & feasible][0] if k else dep[on_day][0]
        assert pd.Timestamp(chosen) == first
        assert hindcast.select_departure(chosen)
        assert pd.Timestamp(ev["departure"].values[hindcast.selected_trip]).normalize() == day
    assert plots.calendar_departure(ev, 7.5, -0.5) is None  # right of Sunday
    assert plots.calendar_departure(ev, 0.5, -40.5) is None  # after the last week


def test_the_calendar_follows_a_limit_change(hindcast):
    """A tighter MSI sail-out limit re-judges the trips (no physics) and the drawn calendar's
    counts follow: each day's "k of n" is the trips' feasible count under the new limit."""
    view = WindowsView(hindcast)  # drawn before the change, rendered (once) after it
    before = int(hindcast.evaluated["feasible"].values.sum())
    limit = hindcast.scenario.msi_sail_out_limit
    try:
        hindcast.scenario.msi_sail_out_limit = 10.0
        ev = hindcast.evaluated
        assert float(ev.attrs["msi_sail_out_limit"]) == 10.0
        after = drawn_cells(view)
        dep = pd.DatetimeIndex(ev["departure"].values).normalize()
        feasible = ev["feasible"].values.astype(bool)
        for date, text in zip(after["date"], after["text"], strict=True):
            on_day = dep == pd.Timestamp(date)
            assert text.startswith(f"{int(feasible[on_day].sum())} of {int(on_day.sum())} ")
        assert int(feasible.sum()) < before
    finally:
        hindcast.scenario.msi_sail_out_limit = limit


def test_the_printed_report_shows_the_windows_as_the_page_does(forecast, hindcast):
    """The one-page report prints the form the page shows: the forecast's grid at its
    departure hours (not the working day's 06–20), the season's calendar of weeks (182 day
    rows would be a pixel each on paper)."""
    from owm_panel.app.report import windows_figure

    figure = windows_figure(forecast)
    cells = [r.data_source.data for r in figure.renderers if "colour" in r.data_source.data]
    assert {round(x0 + 0.5) for x0 in cells[0]["x0"]} == {6, 7, 8, 9, 10, 11, 12}
    days = pd.DatetimeIndex(hindcast.evaluated["departure"].values).normalize().unique()
    figure = windows_figure(hindcast)
    cells = [r.data_source.data for r in figure.renderers if "colour" in r.data_source.data]
    assert len(cells[0]["colour"]) == len(days)  # one cell a day
