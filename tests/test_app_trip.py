"""The trip panels (issue 23, item 5 and the speed panel of item 6) drawn into a Bokeh document
as a served session draws them, without a browser: one time axis that spans the trip shown,
lines without miter spikes, a new limit redrawing only the panels with limits, and with speed
adaptation the speeds sailed, in knots, against the legs' planned speeds.

Expected values come from the results' own trip variables (SI units), converted here with the
international knot (1852 m per hour), never from the plotted data.
"""

import asyncio
import concurrent.futures
import datetime as dt

import numpy as np
import panel as pn
import pytest
from app_fixtures import panel_state_reset  # noqa: F401  (fixture)
from bokeh.document import Document
from bokeh.models import GlyphRenderer, GridPlot, Line

from owm_panel.app.state import PlanState
from owm_panel.app.views import TripView

KN = 1852.0 / 3600.0  # [m/s] one knot


def run(state) -> bool:
    """Run the session's plan to completion (on a fresh loop in another thread)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, state.run()).result()


def drawn(state):
    """The state's trip view drawn into a document that is Panel's current one (the app's
    ``pn.io.hold`` then batches each change as in a served session); its figures, top first."""
    doc = Document()
    pn.state.curdoc = doc
    view = TripView(state)
    root = pn.panel(view).get_root(doc)
    doc.add_root(root)
    return doc, view, root


def figures(root):
    grid = next(iter(root.select({"type": GridPlot})))
    return [fig for fig, *_ in sorted(grid.children, key=lambda c: c[1])]


def sources(fig):
    return [r.data_source for r in fig.renderers if isinstance(r, GlyphRenderer)]


@pytest.fixture(scope="module")
def plan():
    st = PlanState()
    st.scenario.end = st.scenario.start + dt.timedelta(days=1)  # two days: CI time
    assert run(st), st.error
    return st


def at_sea(trip, name):
    return trip[name].values[trip["phase"].values >= 0]


def test_the_panels_share_one_time_axis_that_spans_the_trip_shown(plan):
    doc, _view, root = drawn(plan)
    figs = figures(root)
    assert len(figs) == 5
    # one axis: panning or zooming one panel moves them all
    assert len({id(f.x_range) for f in figs}) == 1
    # its ticks and labels once, under the last panel; every panel at least its height
    assert [any(ax.visible for ax in f.below) for f in figs] == [False] * 4 + [True]
    assert min(f.height for f in figs) >= 160
    # a later trip, then an earlier one: the axis spans each trip, not the union of both
    hours = [int(h) for h in plan.grid["hour"].values]
    for day, hour in ((1, hours[-1]), (0, hours[0])):
        with pn.io.hold(doc, freeze=True):
            plan.select_cell(day, hour)
        t = at_sea(plan.trip, "time")
        x = figs[0].x_range
        assert (np.datetime64(x.start), np.datetime64(x.end)) == (t[0], t[-1])
    # round joins: a miter join draws a spike where a line turns back (the tick marks that
    # the curves showed)
    lines = [r.glyph for f in figs for r in f.renderers
             if isinstance(r, GlyphRenderer) and isinstance(r.glyph, Line)]
    assert len(lines) >= 8 and {g.line_join for g in lines} == {"round"}


def test_a_new_limit_redraws_only_the_panels_with_limits(plan):
    _doc, _view, root = drawn(plan)
    figs = figures(root)
    # what each panel's sources hold: a source given new data holds another object
    held = [[s.data for s in sources(f)] for f in figs]
    before = plan.scenario.msi_sail_out_limit
    plan.scenario.msi_sail_out_limit = before + 3.0
    try:
        touched = [i for i, f in enumerate(figs)
                   if any(s.data is not d for s, d in zip(sources(f), held[i], strict=True))]
        assert touched == [1]  # the MSI limit line; no other panel's data is sent again
        assert any(np.isclose(np.asarray(s.data.get("msi", []), float), before + 3.0).any()
                   for s in sources(figs[1]))  # the sail-out limit drawn at its new value
    finally:
        plan.scenario.msi_sail_out_limit = before


def test_with_speed_adaptation_a_panel_shows_the_speeds_sailed_in_knots(plan):
    doc, view, root = drawn(plan)
    assert len(figures(root)) == 5  # planned speeds: no speed panel, the note says why
    note = view.__panel__().objects[-1].object
    assert "speed adaptation" in note
    target = float(np.median(plan.evaluated["msi_max_sail_out"].values))  # binds on half
    plan.scenario.param.update(adapt_target="msi", adapt_limit=target, adapt_floor_kn=10.0,
                               adapt_phases=["sail-out"])
    try:
        assert run(plan), plan.error
        trips = plan.last_run.trips
        slowed = (trips["speed_over_ground"] < trips["planned_speed"] - 0.1).any("step")
        assert slowed.any()  # the target binds: some trips were sailed slower than planned
        with pn.io.hold(doc, freeze=True):
            plan.select_departure(trips["departure"].values[int(np.argmax(slowed.values))])
        figs = figures(root)
        assert len(figs) == 6 and view.__panel__().objects[-1].object == ""
        trip = plan.trip
        by_label = {item.label["value"]: item.renderers[0].data_source.data[
                        item.renderers[0].glyph.y] for item in figs[5].legend[0].items}
        for label, name in (("through the water", "speed_through_water"),
                            ("over ground", "speed_over_ground"),
                            ("planned (leg)", "planned_speed")):
            np.testing.assert_allclose(np.asarray(by_label[label], float),
                                       at_sea(trip, name) / KN, rtol=1e-12)
        # the skipper's slowing down shows: over ground below the leg's planned speed
        assert (np.asarray(by_label["over ground"], float)
                < np.asarray(by_label["planned (leg)"], float) - 0.1 / KN).any()
        # adaptation off again: the five panels, and the note
        plan.scenario.adapt_target = "none"
        assert run(plan), plan.error
        assert len(figures(root)) == 5
        assert "speed adaptation" in view.__panel__().objects[-1].object
    finally:
        if plan.scenario.adapt_target != "none":
            plan.scenario.adapt_target = "none"
            assert run(plan), plan.error
