"""Limit changes in the app send new columns to the plots' Bokeh sources instead of redrawing
through HoloViews (issue 6, < 200 ms). The columns sent must be exactly what HoloViews would
draw for the new data: each case draws element A, patches it with B's columns and compares
the source with a fresh HoloViews drawing of B."""

import asyncio
import concurrent.futures

import holoviews as hv
import numpy as np
import pytest
from bokeh.document import Document

from owm_panel.app import plots, views
from owm_panel.app.state import PlanState, live_grid
from owm_panel.windows import Criteria


@pytest.fixture(scope="module")
def plan():
    state = PlanState()
    # on a thread of its own: Playwright's sync API may run an event loop in this one
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, state.run()).result()
    return state


def _draw(element, hook=None):
    """Render ``element`` into a document; return its data source."""
    caught = {}

    def keep(plot, el):
        caught["source"] = plot.handles["source"]

    element = element.opts(hooks=[keep] + ([hook] if hook else []))
    plot = hv.renderer("bokeh").get_plot(element)
    Document().add_root(plot.state)
    return caught["source"]


def _assert_same_source(patched, fresh):
    assert set(patched.data) == set(fresh.data)
    for name, value in fresh.data.items():
        a, b = np.asarray(patched.data[name]), np.asarray(value)
        if a.dtype.kind in "fM":
            np.testing.assert_array_equal(a, b, err_msg=name)
        else:
            assert list(a) == list(b), name


def _live(element):
    live = views._LiveSources()
    source = _draw(element, live.hook)
    return live, source


def test_window_cells_patched_like_a_fresh_drawing(plan):
    grid = plan.grid
    live, source = _live(plots.window_cells(grid, selected=(0, 8)))  # as the app draws it
    stricter = live_grid(plan.last_run.grid, Criteria(msi_sail_out_limit=12.0, rungs=5))
    assert live.patch(plots.window_cell_frame(stricter, selected=(1, 11)))
    _assert_same_source(source, _draw(plots.window_cells(stricter, selected=(1, 11))))
    # the limit moved cells from green to red
    assert list(source.data["colour"]) != list(_draw(plots.window_cells(
        grid, selected=(0, 8))).data["colour"])


def test_titles_trip_marks_and_markers_patched_like_fresh_drawings(plan):
    stricter = live_grid(plan.last_run.grid, Criteria(msi_sail_out_limit=12.0, rungs=5))
    live, source = _live(plots.window_titles(plan.grid))
    assert live.patch(plots.window_title_columns(stricter))
    _assert_same_source(source, _draw(plots.window_titles(stricter)))
    assert "≤ 12 %" in source.data["text"][1]

    trip, verdict = plan.trip, plan.verdict
    failing = {**verdict, "limits": (12.0, 0.8, 50.0), "failure": "sail-out MSI",
               "failure_time": trip["time"].values[30]}
    for i in range(2):
        limit, failure = plots.trip_marks(trip, verdict)[i].values()
        live_limit, limit_source = _live(limit)
        live_failure, failure_source = _live(failure)
        new_limit, new_failure = plots.trip_mark_columns(trip, failing)[i]
        assert live_limit.patch(new_limit) and live_failure.patch(new_failure)
        fresh_limit, fresh_failure = plots.trip_marks(trip, failing)[i].values()
        _assert_same_source(limit_source, _draw(fresh_limit))
        _assert_same_source(failure_source, _draw(fresh_failure))
    assert len(failure_source.data["x"]) == 1  # the MSI panel shows the sail-out failure

    live, source = _live(plots.vessel_marker(None))
    assert live.patch(plots.vessel_marker_columns((7.8, 55.6)))
    _assert_same_source(source, _draw(plots.vessel_marker((7.8, 55.6))))
    live, source = _live(plots.failure_marker((7.9, 55.55)))
    assert live.patch(plots.failure_marker_columns(None))
    _assert_same_source(source, _draw(plots.failure_marker(None)))


def test_a_glyph_value_drawn_as_one_constant_is_redrawn_not_patched(plan):
    # every cell selected → constant outline columns → HoloViews draws one line colour
    frame = plots.window_cell_frame(plan.grid)
    live, source = _live(plots.window_cells(plan.grid))
    assert "line_color" not in source.data  # no selection: the outline is one glyph value
    assert not live.patch(plots.window_cell_frame(plan.grid, selected=(1, 11)))
    assert list(source.data["edge"]) == list(frame["edge"])


def test_a_source_needing_an_unknown_column_is_not_patched(plan):
    live, source = _live(plots.window_titles(plan.grid))
    before = dict(source.data)
    assert not live.patch({"x": [0.0], "y": [1.0]})  # no "text": redraw instead
    assert list(source.data["text"]) == list(before["text"])


def test_the_grid_drawn_before_the_first_results_follows_later_limit_changes():
    """The page is drawn before its first run ends (no grid yet); after the run, a limit change
    must reach the source the grid's figure draws now, not one a redraw left behind."""
    import gc

    from bokeh.models import Plot

    from owm_panel.app import main, state

    state._RUNS.clear()  # no results from an earlier test: the page opens empty
    doc = Document()
    page = main.create_app()
    page.server_doc(doc)
    plan = page.app_state
    assert plan.grid is None
    view = next(o for o in gc.get_objects()
                if isinstance(o, views.WindowsView) and o.state is plan)

    def drawn_colours():
        sources = [r.data_source for f in doc.models if isinstance(f, Plot)
                   for r in f.renderers if "block" in getattr(r, "data_source", {}).data]
        assert len(sources) == 1
        return list(sources[0].data["colour"])

    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, plan.run()).result()
    before = drawn_colours()
    plan.scenario.msi_sail_out_limit = 12.0
    after = drawn_colours()
    want = plots.window_cell_frame(plan.grid, selected=view._selected())["colour"].tolist()
    assert after == want and after != before


def _layer_sources(trip):
    """Fresh drawings of every layer of the trip plot's five panels: their data sources."""
    caught = [[[] for _ in panel] for panel in plots.trip_body_columns(None)]
    hooks = [[[lambda plot, el, got=got: got.append(plot.handles["source"])] for got in panel]
             for panel in caught]
    for body in plots.trip_bodies(trip, hooks=hooks):
        Document().add_root(hv.renderer("bokeh").get_plot(body).state)
    return [[got[-1] for got in panel] for panel in caught]


def test_a_new_trip_is_sent_to_the_drawn_trip_plot_and_map(monkeypatch):
    """Selecting another trip (or a re-run) sends the new trip's columns to the sources drawn
    already, without a HoloViews redraw (~1 s on the server), and the axes fit in the browser.
    """
    import gc

    from owm_panel.app import main

    doc = Document()
    page = main.create_app()
    page.server_doc(doc)
    plan = page.app_state
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, plan.run()).result()
    trip_view = next(o for o in gc.get_objects()
                     if isinstance(o, views.TripView) and o.state is plan)
    map_view = next(o for o in gc.get_objects()
                    if isinstance(o, views.MapView) and o.state is plan)
    calls = []
    for name in ("trip_bodies", "phase_spans", "trip_track", "trip_marks"):
        real = getattr(plots, name)
        monkeypatch.setattr(plots, name, lambda *a, _real=real, _n=name, **k: (
            calls.append(_n), _real(*a, **k))[1])
    first = plan.trip
    plan.selected_trip = 20
    trip = plan.trip
    assert trip is not first and trip["departure"].values != first["departure"].values
    assert calls == []  # nothing redrawn through HoloViews
    fresh = _layer_sources(trip)
    for i, panel in enumerate(trip_view._body_sources):
        for j, live in enumerate(panel):
            assert len(live.sources) == 1
            _assert_same_source(live.sources[0][0], fresh[i][j])
    spans = trip_view._span_sources[0].sources[0][0]
    _assert_same_source(spans, _draw(plots.phase_spans(trip)))
    assert list(spans.data["time"]) == [trip["time"].values[0],
                                        *trip["time"].values[trip["phase"].values == 1][:1],
                                        *trip["time"].values[trip["phase"].values == 2][:1]]
    _assert_same_source(map_view._track.sources[0][0], _draw(plots.trip_track(trip)))
    # every panel's axes are those of a fresh drawing of the new trip, on the range models
    # HoloViews draws with (its pointer stream clips the pointer to them)
    for i, live in enumerate(trip_view._ranges):
        element = plots.phase_spans(trip) * plots.trip_bodies(trip)[i]
        if i < 2:
            element = element * plots.trip_marks(trip, plan.verdict)[i]
        fresh = hv.renderer("bokeh").get_plot(element.opts(**plots.trip_panel_options(i)))
        (x_range, y_range), = live.ranges
        assert np.datetime64(x_range.start) == trip["time"].values[0]
        assert np.datetime64(x_range.end) == trip["time"].values[trip["phase"].values >= 0][-1]
        assert (y_range.start, y_range.end) == pytest.approx(
            (fresh.handles["y_range"].start, fresh.handles["y_range"].end), rel=1e-12)
    # a stricter limit below the data keeps the axis; a laxer one above it widens the axis
    plan.scenario.msi_sail_out_limit = 80.0
    (_, msi_range), = trip_view._ranges[1].ranges
    assert msi_range.end == pytest.approx(80.0 + 0.1 * (80.0 - msi_range.start) / 1.1, rel=1e-6)


def test_a_limit_change_sends_new_texts_and_no_stylesheets():
    """The summary, the "why" line and the trip's title follow a limit change with their
    new text alone: no stylesheet of any pane changes (Panel 1.9 re-sent a text pane's
    stylesheets on a session's first change, with three it had not had, and the browser
    took ~2.3 s to restyle the page)."""
    from bokeh.models import ImportedStyleSheet
    from panel.io.resources import LOCAL_DIST
    from panel.io.state import set_curdoc

    from owm_panel.app import main

    doc = Document()
    doc._template_variables["dist_url"] = LOCAL_DIST  # as main._local_stylesheets serves it
    with set_curdoc(doc):
        page = main.create_app()
        page.server_doc(doc)
    plan = page.app_state
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        pool.submit(asyncio.run, plan.run()).result()
    texts = {c: next(m for m in doc.models if c in (getattr(m, "css_classes", None) or []))
             for c in ("owm-summary", "owm-why")}
    before = {c: m.text for c, m in texts.items()}
    events = []
    doc.on_change(events.append)
    with set_curdoc(doc):
        plan.scenario.msi_sail_out_limit = 12.0
    changed = {(e.model.id, e.attr) for e in events if hasattr(e, "attr")}
    assert not [c for c in changed if c[1] == "stylesheets"]
    assert all(texts[c].text != before[c] for c in texts)
    feasible = int(plan.evaluated["feasible"].values.sum())
    assert f"{feasible} of {plan.evaluated.sizes['trip']} departures feasible" in html_text(
        texts["owm-summary"].text)
    assert not any(isinstance(m, ImportedStyleSheet) and "bootstrap.min.css" in str(m.url)
                   for c in texts.values() for m in c.stylesheets)


def html_text(text: str) -> str:
    import html
    import re

    return re.sub(r"<[^>]+>", "", html.unescape(text))
