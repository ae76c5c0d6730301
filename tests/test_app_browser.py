"""The app in real headless Chromium (Debian's package, through Playwright), fully offline.

One server and one page serve the whole module (a page takes seconds to build on a 2-core
machine); the tests run in file order, each on the state the previous one left, and each fails
if the page asked for anything off the machine (``offline_page``). Expected values come from a
run of the same scenario in this process, not from the app. Screenshots of every view and the
measured latencies go to ``test-artifacts/``.
"""

import csv
import io
import os
import time

import numpy as np
import pandas as pd
import pytest
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    browser_type_launch_args,
    expected_summary,
    open_page,
    panel_state_reset,
    phase_max,
    start_server,
    stays_offline,
)

from owm_panel import compare, windows
from owm_panel.app.state import DEFAULT_SCENARIO
from owm_panel.scenario import Scenario, load_inputs, make_engine, run
from owm_panel.windows import Criteria

pytestmark = pytest.mark.browser
TIMEOUT = 90_000  # [ms] a loaded CI machine builds a page slowly



@pytest.fixture(scope="module")
def reference():
    """The default plan run in this process (its time, in the latency line: how fast this
    machine was then; these machines are shared)."""
    t0 = time.perf_counter()
    res = run(Scenario.from_toml(DEFAULT_SCENARIO))
    REFERENCE_SECONDS.append(time.perf_counter() - t0)
    return res


REFERENCE_SECONDS = []


@pytest.fixture(scope="module")
def app(tmp_path_factory, browser):
    t_command = time.perf_counter()
    server = start_server(tmp_path_factory.mktemp("browser"))
    t_listening = time.perf_counter()
    opened = open_page(browser, server, timeout=TIMEOUT, accept_downloads=True)
    t_results = time.perf_counter()
    page = opened["page"]
    # the trip plot joins the page once it is shown (main.create_app): its first panel drawn
    page.wait_for_function("() => owm.source(d => 'bow_heave' in d) !== undefined",
                           polling="raf")
    # from the command to the forecast's results in the page (the browser already running),
    # and to the trip plot below them
    timings = (t_listening - t_command, t_results - t_command, time.perf_counter() - t_command)
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "app_latency.txt").write_text("", encoding="utf-8")
    try:
        yield {**opened, "server": server, "timings": {"opened": timings}}
    finally:
        opened["context"].close()
        server.stop()


@pytest.fixture
def offline_page(app):
    """The module's page; the test fails if it requested anything off the machine."""
    with stays_offline(app) as page:
        yield page


def report(line: str) -> None:
    """Print a measured latency (the closing note quotes these lines) and keep it in
    ``test-artifacts/app_latency.txt`` with the machine's load at the time."""
    line = (f"latency on the forecast: {line}; load average {os.getloadavg()[0]:.1f} on "
            f"{os.cpu_count()} cores")
    with open(ARTIFACTS / "app_latency.txt", "a", encoding="utf-8") as f:
        f.write(line + "\n")
    print(line)


def text(page, css):
    return page.locator(f"{css} p").first.inner_text()


def column(page, source, name):
    return page.evaluate(f"owm.column(owm.{source}(), {name!r})")


def wait_change(page, expression, old, *, timeout=TIMEOUT):
    """Wait until a JS expression's value differs from ``old``; return the new value."""
    page.wait_for_function(f"old => ({expression}) !== old", arg=old, timeout=timeout,
                           polling="raf")
    return page.evaluate(f"() => {expression}")


def shot(page, css, name):
    page.locator(css).first.screenshot(path=str(ARTIFACTS / f"app_{name}.png"))


def test_app_opens_offline_on_the_forecast(offline_page, reference, app):
    page = offline_page
    trips = reference.trips
    feasible = ((phase_max(trips, "msi", 0) <= 25) & (phase_max(trips, "bow_heave", 1) <= 0.6)
                & (phase_max(trips, "msi", 2) <= 50))
    assert f"{int(feasible.sum())} of {feasible.size} departures feasible" in text(
        page, ".owm-summary")
    assert page.locator(".owm-scenario select").input_value().endswith(
        "horns_rev3_forecast.toml")
    # the grid's columns: the departure hours 06–12 (not the working day's 06–20)
    departures = sorted(Scenario.from_toml(DEFAULT_SCENARIO).departure_hours)
    assert len(column(page, "grid", "colour").split("|")) == 3 * len(departures) * (
        reference.grid["date"].size)
    page.screenshot(path=str(ARTIFACTS / "app_page.png"), full_page=True)
    for css, name in ((".owm-map", "map"), (".owm-windows", "windows"), (".owm-trip", "trip"),
                      (".owm-why", "why")):
        shot(page, css, name)
    listening, results, trip = app["timings"]["opened"]
    report(f"opening: `owm-panel serve` listening {listening:.1f} s after the command, the "
           f"forecast's results in the page {results:.1f} s after it, the trip plot below them "
           f"{trip:.1f} s; the forecast's first simulation in the test process "
           f"{REFERENCE_SECONDS[0]:.2f} s (this machine's speed at the time)")


#: Arms a timer in the page: the time of the next Enter key event and of the grid's next data.
IN_PAGE_TIMER = """() => {
  const timer = window.owmTimer = {enter: NaN, data: NaN};
  document.addEventListener('keydown', e => { if (e.key === 'Enter') timer.enter =
      performance.now(); }, {capture: true, once: true});
  const src = owm.grid();
  src.properties.data.change.connect(() => { if (isNaN(window.owmTimer.data))
      window.owmTimer.data = performance.now(); });
}"""


def test_limit_change_redraws_the_window_grid(offline_page, reference, app):
    page = offline_page
    colours = column(page, "grid", "colour")
    before_png = page.locator(".owm-grid").screenshot()
    box = page.locator(".owm-msi-out input")
    box.fill("12")
    start = time.perf_counter()
    box.press("Enter")
    new = wait_change(page, "owm.column(owm.grid(), 'colour')", colours)
    latency = time.perf_counter() - start
    trips, grid = reference.trips, reference.grid
    feasible = ((phase_max(trips, "msi", 0) <= 12) & (phase_max(trips, "bow_heave", 1) <= 0.6)
                & (phase_max(trips, "msi", 2) <= 50))
    page.locator(".owm-summary p",
                 has_text=f"{int(feasible.sum())} of {feasible.size} departures feasible"
                 ).wait_for()
    # the MSI-out block: every cell above 12 % is now red (or dark red at night)
    statuses = column(page, "grid", "status").split("|")
    blocks = column(page, "grid", "block").split("|")
    red_out = sum(b.startswith("Max MSI Port") and s.startswith("exceeded")
                  for b, s in zip(blocks, statuses, strict=True))
    assert red_out == int((grid["msi_max_out"].sel(hour=list(range(6, 13))).values > 12).sum())
    assert new != colours and page.locator(".owm-grid").screenshot() != before_png
    # more samples of the same latency (the first change of a session also warms caches),
    # also timed inside the page: from the Enter key event to the grid's new data (without
    # Playwright's polling and its round trips to this process)
    samples, in_page = [], []
    for value in ("16", "12", "16", "12", "16", "12"):
        old = column(page, "grid", "colour")
        box.fill(value)
        page.evaluate(IN_PAGE_TIMER)
        start = time.perf_counter()
        box.press("Enter")
        wait_change(page, "owm.column(owm.grid(), 'colour')", old)
        samples.append(time.perf_counter() - start)
        in_page.append(page.evaluate("() => (window.owmTimer.data - window.owmTimer.enter)")
                       / 1000.0)
    report(f"threshold change, in the page from the Enter key to the grid's new data "
           f"{1000 * np.median(in_page):.0f} ms median of {len(in_page)} (max "
           f"{1000 * max(in_page):.0f} ms); seen by Playwright (its polling and round trips "
           f"included) {1000 * np.median(samples):.0f} ms median (max "
           f"{1000 * max(samples):.0f} ms; first change of the session {1000 * latency:.0f} ms)")
    # rungs: the bow-heave limit follows (5 − 1) × 0.20 m, and the grid's bow-heave block
    rungs = page.locator(".owm-rungs input")
    old = column(page, "grid", "block")
    rungs.fill("5")
    page.evaluate(IN_PAGE_TIMER)
    rungs.press("Enter")
    page.locator(".owm-bow-limit p", has_text="(5 − 1) × 0.20 m = 0.80 m").wait_for()
    blocks = wait_change(page, "owm.column(owm.grid(), 'block')", old)
    assert "Bow heave at the site ≤ 0.80 m" in blocks
    rung = page.evaluate("() => (window.owmTimer.data - window.owmTimer.enter)") / 1000.0
    report(f"rung change, in the page from the Enter key to the grid's new data "
           f"{1000 * rung:.0f} ms")
    shot(page, ".owm-windows", "windows_after_limit")


#: Arms a timer in the page: the next click, and the next data of the map's track and of the
#: trip plot's phase spans.
CLICK_TIMER = """() => {
  const timer = window.owmClick = {click: NaN, track: NaN, spans: NaN};
  document.addEventListener('click', () => { timer.click = performance.now(); },
                            {capture: true, once: true});
  owm.track().properties.data.change.connect(() => { if (isNaN(timer.track))
      timer.track = performance.now(); });
  owm.source(d => 'time' in d && 'time_end' in d).properties.data.change.connect(() => {
      if (isNaN(timer.spans)) timer.spans = performance.now(); });
}"""


def test_click_a_departure_selects_the_trip_everywhere(offline_page, reference):
    page = offline_page
    grid = reference.grid
    n = grid.sizes["date"]
    # 19 Nov 11:00 in the MSI-out block (the seed's Figure 9 trip)
    day, hour = 1, 11
    y = (2 - 1) * (n + 1) + n - 1 - day + 0.5
    page.locator(".owm-grid").scroll_into_view_if_needed()
    x, py = page.evaluate(f"owm.pixel(owm.grid(), {hour}, {y})")
    track = column(page, "track", "msi")
    page.evaluate(CLICK_TIMER)
    page.mouse.click(x, py)
    page.locator(".owm-trip-title h3", has_text="Mon 19 Nov 2018 11:00").wait_for()
    shown = np.array(wait_change(page, "owm.column(owm.track(), 'msi')", track).split("|"),
                     dtype=float)
    page.wait_for_function("() => !isNaN(window.owmClick.spans)", polling="raf")
    clicked = page.evaluate("() => [window.owmClick.track - window.owmClick.click, "
                            "window.owmClick.spans - window.owmClick.click]")
    report(f"grid click, in the page from the click to the map's new track "
           f"{clicked[0]:.0f} ms and to the trip plot's new phase spans {clicked[1]:.0f} ms")
    # the map's track is that trip's transit steps, coloured by their MSI
    i = int(np.nonzero(reference.trips["departure"].values
                       == np.datetime64("2018-11-19T11:00"))[0][0])
    one = reference.trips.isel(trip=i)
    phase = one["phase"].values[one["phase"].values >= 0]
    msi = one["msi"].values[one["phase"].values >= 0]
    moving = phase != 1
    np.testing.assert_allclose(shown, msi[:-1][moving[:-1] & moving[1:]], rtol=1e-9)
    # the why sentence is windows.explain of that trip under the limits set so far
    criteria = Criteria(msi_sail_out_limit=12.0, rungs=5)
    expected = windows.explain(windows.evaluate_trips(reference.trips, criteria), i)
    page.locator(".owm-why p", has_text=expected).wait_for()
    # the pointer over the trip plot puts the vessel on the map at that time
    plot = page.locator(".owm-trip-plot")
    plot.scroll_into_view_if_needed()
    box = plot.bounding_box()
    for share in (0.3, 0.4, 0.5):  # a few pointer moves over the first panel
        page.mouse.move(box["x"] + box["width"] * share, box["y"] + 120, steps=3)
    page.wait_for_function("() => Array.from(owm.marks().data.what).includes('vessel')",
                           polling="raf")
    shot(page, ".owm-trip", "trip_selected")
    shot(page, ".owm-map", "map_selected")


def test_drag_a_waypoint_moves_the_route_and_changes_results(offline_page, app):
    page = offline_page
    lon = [float(v) for v in column(page, "waypoints", "lon").split("|")]
    lat = [float(v) for v in column(page, "waypoints", "lat").split("|")]
    legs = column(page, "legs", "lon1")
    why = page.evaluate("owm.text('.owm-why')")
    status = text(page, ".owm-status")
    page.locator(".owm-map").scroll_into_view_if_needed()
    x0, y0 = page.evaluate(f"owm.pixel(owm.waypoints(), {lon[4]}, {lat[4]})")
    x1, y1 = page.evaluate(f"owm.pixel(owm.waypoints(), {lon[4] - 0.04}, {lat[4] - 0.015})")
    points = column(page, "waypoints", "lon")
    # The map's hover hit-tests every pointer move; in a loaded headless browser that delays
    # the gesture's first move past the waypoint, and the drag then grabs nothing (on main as
    # well). The hover is switched off for the gesture (Bokeh's public ``active``).
    page.evaluate("() => owm.figures().flatMap(f => f.toolbar.tools).filter("
                  "t => t.type == 'HoverTool').forEach(t => { t.active = false; })")
    moved = False
    for _ in range(2):
        page.mouse.move(x0, y0)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(x0 + (x1 - x0) * k / 10, y0 + (y1 - y0) * k / 10)
        start = time.perf_counter()
        page.mouse.up()
        # Headless Chromium sometimes loses the first gesture on the map (the waypoints do not
        # move at all, in the page as drawn before this change too): drag once more then.
        # Polled, not waited for: a Playwright error caught here would keep the sync API's
        # greenlet frames alive past the browser's end (a crash when collected later).
        deadline = time.monotonic() + 5.0
        while not moved and time.monotonic() < deadline:
            moved = column(page, "waypoints", "lon") != points
            page.wait_for_timeout(50)
        if moved:
            break
    page.evaluate("() => owm.figures().flatMap(f => f.toolbar.tools).filter("
                  "t => t.type == 'HoverTool').forEach(t => { t.active = true; })")
    assert moved, "two drags of the waypoint did not move it"
    wait_change(page, "owm.column(owm.legs(), 'lon1')", legs)  # the route is redrawn
    # the re-run's results reach the page: the selected trip's "why" changes
    wait_change(page, "owm.text('.owm-why')", why)
    latency = time.perf_counter() - start
    page.locator(".owm-status p", has_text="trips simulated").wait_for()
    assert text(page, ".owm-status") != status
    moved = [float(v) for v in column(page, "waypoints", "lon").split("|")]
    assert moved[4] == pytest.approx(lon[4] - 0.04, abs=0.01)
    cells = page.locator(".owm-route-table .tabulator-cell[tabulator-field='lon']")
    assert float(cells.nth(4).inner_text()) == pytest.approx(moved[4], abs=1e-3)
    report(f"route change (drag, re-run, redraw) {1000 * latency:.0f} ms")
    shot(page, ".owm-map", "map_after_drag")


#: Arms a timer in the page: the next Enter key event and the trip plot's next phase spans.
WORK_TIMER = """() => {
  const timer = window.owmWork = {enter: NaN, data: NaN};
  document.addEventListener('keydown', e => { if (e.key === 'Enter') timer.enter =
      performance.now(); }, {capture: true, once: true});
  const src = owm.source(d => 'time' in d && 'time_end' in d);
  src.properties.data.change.connect(() => { if (isNaN(window.owmWork.data))
      window.owmWork.data = performance.now(); });
}"""
SPANS = "owm.source(d => 'time' in d && 'time_end' in d)"


def test_a_work_duration_change_moves_the_sail_in_of_the_trip_shown(offline_page):
    """The trip plot follows a work-duration change (its states come from the memo and the
    look-ahead of the last run: tests/test_app_state.py); timed inside the page."""
    page = offline_page
    box = page.locator(".owm-operation-hours input")
    hours = float(box.input_value())
    in_page = []
    for value in (hours - 0.5, hours, hours - 0.5, hours):
        page.wait_for_function("() => (owm.text('.owm-status') || '').includes('simulated')",
                               timeout=TIMEOUT)
        # and the run's look-ahead done (the Run button enabled again): a change made during
        # it waits for it, which is the previous run's time, not this change's
        page.locator(".owm-run button:not([disabled])").wait_for(timeout=TIMEOUT)
        before = page.evaluate(f"() => Array.from({SPANS}.data.time_end)")
        box.fill(f"{value:g}")
        page.evaluate(WORK_TIMER)
        box.press("Enter")
        page.wait_for_function(f"old => Array.from({SPANS}.data.time_end).join() !== old.join()",
                               arg=before, timeout=TIMEOUT, polling="raf")
        starts = page.evaluate(f"() => Array.from({SPANS}.data.time)")
        ends = page.evaluate(f"() => Array.from({SPANS}.data.time_end)")
        # the operation span lasts the work duration (to a step), the sail-in starts after it
        assert (ends[1] - starts[1]) / 3.6e6 == pytest.approx(value, abs=1.5 / 60)
        assert starts[2] > ends[1]
        in_page.append(page.evaluate("() => window.owmWork.data - window.owmWork.enter") / 1e3)
    page.locator(".owm-status p", has_text="states new").wait_for()
    report(f"work-duration change, in the page from the Enter key to the trip plot's new "
           f"data {1000 * np.median(in_page):.0f} ms median of {len(in_page)} (max "
           f"{1000 * max(in_page):.0f} ms; in order "
           f"{', '.join(f'{1000 * t:.0f}' for t in in_page)} ms)")


def test_download_the_windows_csv(offline_page):
    page = offline_page
    summary = text(page, ".owm-summary")
    with page.expect_download() as info:
        page.locator(".owm-csv button").click()
    path = info.value.path()
    rows = list(csv.DictReader(io.StringIO(open(path, encoding="utf-8").read())))
    # the plan's whole title in the name, word by word (issue 23: it was cut at "…_nov_201")
    assert info.value.suggested_filename == (
        "horns_rev_3_5_day_forecast_18_22_nov_2018_synthetic_sample_windows.csv")
    assert len(rows) == 35
    feasible = sum(r["verdict"] == "feasible" for r in rows)
    assert summary.startswith(f"{feasible} of 35 departures feasible")
    assert all(pd.Timestamp(r["departure [UTC]"]).hour in range(6, 13) for r in rows)


def test_html_report_opens_offline(offline_page, app, tmp_path):
    page = offline_page
    with page.expect_download() as info:
        page.locator(".owm-report button").click()
    assert info.value.suggested_filename.endswith("_report.html")
    path = tmp_path / info.value.suggested_filename  # with its suffix: opened as HTML
    info.value.save_as(path)
    html = open(path, encoding="utf-8").read()
    assert "<title>owm_panel report: Horns Rev 3" in html
    report = page.context.new_page()  # the same offline routing
    before = len(app["blocked"])
    report.goto(f"file://{path}")
    report.wait_for_function("() => window.Bokeh !== undefined && Bokeh.documents.length > 0")
    report.get_by_text("Go / no-go per day").wait_for()
    report.locator(".owm-report-trip", has_text="Trip departing").wait_for()
    figures = report.evaluate("() => Bokeh.documents[0].roots().length")
    assert figures >= 5  # window grid, bow heave and MSI of the trip, Figures 11 and 12
    report.screenshot(path=str(ARTIFACTS / "app_report.png"), full_page=True)
    report.close()
    assert app["blocked"][before:] == []


def test_malformed_upload_is_shown_and_the_session_keeps_working(offline_page, tmp_path):
    page = offline_page
    bad = tmp_path / "broken.toml"
    bad.write_text("[data\nmetocean = 1\n", encoding="utf-8")
    page.locator(".owm-upload input[type=file]").set_input_files(str(bad))
    page.locator(".owm-error", has_text="not valid TOML").wait_for()
    colours = column(page, "grid", "colour")
    box = page.locator(".owm-msi-out input")
    box.fill("30")
    box.press("Enter")
    wait_change(page, "owm.column(owm.grid(), 'colour')", colours)


def test_comparison_view_shows_the_hs_pair_of_the_current_limits(offline_page, reference):
    """The comparison tab: the Hs planner calibrated to the limits set so far (MSI out 30 %,
    bow heave 0.80 m), with the success rate of the motion planner recomputed here."""
    page = offline_page
    page.locator(".owm-tabs .bk-tab", has_text="Comparison").click()
    calibration = page.locator(".owm-calibration p", has_text="Hs sail-out")
    calibration.wait_for()
    shown = calibration.inner_text()
    assert "For MSI ≤ 30 % and bow heave ≤ 0.80 m" in shown
    current = compare.calibrate(compare.trip_maxima(reference.trips), msi_limits=[30.0],
                                bow_limits=[0.8]).isel(msi_limit=0, bow_heave_limit=0)
    assert (f"Hs sail-out ≤ {float(current['hs_sail_out_limit']):.2f} m, Hs at the site ≤ "
            f"{float(current['hs_site_limit']):.2f} m") in shown
    assert (f"success rates {100 * float(current['success_rate_motion']):.0f} % vs "
            f"{100 * float(current['success_rate_hs']):.0f} % of "
            f"{int(current.attrs['n_known'])} known trips") in shown
    shot(page, ".owm-comparison", "comparison")


def test_speed_adaptation_and_validation_views(offline_page, tmp_path):
    """Issue 10: adaptation on → the comparison with the planned speeds and the adapted window
    grid; a synthetic motion log uploaded → the statistics of compare_windows; a bad log → a
    one-line error."""
    from app_fixtures import write_log_csv

    from owm_panel import metocean, validation

    page = offline_page
    page.locator(".owm-tabs .bk-tab", has_text="Plan").click()
    page.locator(".owm-summary p", has_text="departures feasible").wait_for()
    values = column(page, "grid", "value")
    assert "off" in text(page, ".owm-adapt-summary")
    page.locator(".owm-adapt-enabled input[type=checkbox]").check()
    target = page.locator(".owm-adapt-target input")
    target.fill("12")
    target.press("Enter")
    page.locator(".owm-adapt-apply button").click()
    page.locator(".owm-adapt-summary p", has_text="vs planned speeds").wait_for()
    summary = text(page, ".owm-adapt-summary")
    assert "msi ≤ 12" in summary and "extra transit time mean" in summary
    wait_change(page, "owm.column(owm.grid(), 'value')", values)  # the adapted transits
    shot(page, ".owm-adapt", "adaptation")
    shot(page, ".owm-windows", "windows_adapted")
    # validation: a log simulated from the demo CTV's RAOs in the forecast's own sea at the
    # site (sea and swell at 07:30, the vessel lying still on course 20°)
    sc = Scenario.from_toml(DEFAULT_SCENARIO)
    met, bathy, rao = load_inputs(sc)
    at = metocean.sample(met, np.array(["2018-11-21T07:30"], "datetime64[ns]"),
                         np.array([7.744]), np.array([55.65]), bathymetry=bathy)
    parts = {k: [float(np.squeeze(at[f"{k}_{p}"])) for p in ("sea", "swell")]
             for k in ("hs", "tp", "dir")}
    log = validation.synthetic_log(
        rao, hs=parts["hs"], tp=parts["tp"], beta=[(20.0 - d - 180.0) % 360 for d in parts["dir"]],
        speed=0.0, depth=float(np.squeeze(at["depth"])), duration_s=3 * 1200.0,
        rng=np.random.default_rng(3), start="2018-11-21T07:00", lon=7.744, lat=55.65, course=20.0)
    path = write_log_csv(log, tmp_path / "ctv_log.csv")
    stats = validation.window_statistics(validation.read_motion_log(path), window="20min",
                                         bow_point=tuple(rao.attrs["bow_point"][:2]),
                                         measure=sc.msi_measure)
    pred = validation.predict_windows(stats, met, bathy, make_engine(sc, rao),
                                      measure=sc.msi_measure, msi_channel=sc.msi_point)
    want = validation.compare_windows(stats, pred)
    page.locator(".owm-tabs .bk-tab", has_text="Validation").click()
    page.locator(".owm-log-upload input[type=file]").set_input_files(str(path))
    page.locator(".owm-validation-stats", has_text="3 windows of 20min").wait_for()
    shown = page.evaluate("owm.text('.owm-validation-stats')")
    for q in ("bow_heave", "msi"):
        c = want[q]
        assert f"{c['bias']:+.3f}" in shown and f"{c['rmse']:.3f}" in shown
    page.wait_for_function("() => owm.figures().filter(f => f.renderers.some(r => "
                           "r.data_source && r.data_source.data.measured?.length == 3)"
                           ").length == 2",
                           polling="raf")  # both scatter plots hold the three windows
    shot(page, ".owm-validation", "validation")
    bad = tmp_path / "bad_log.csv"
    bad.write_text("time,lon,lat\n2018-11-21T07:00:00,7.7,55.6\n", encoding="utf-8")
    page.locator(".owm-log-upload input[type=file]").set_input_files(str(bad))
    page.locator(".owm-log-error", has_text="has no column 'heave_m'").wait_for()
    assert "3 windows of 20min" in page.evaluate("owm.text('.owm-validation-stats')")
    # the forecast has no alternative routes: the route-choice view says so
    page.locator(".owm-tabs .bk-tab", has_text="Route choice").click()
    page.locator(".owm-routes-intro", has_text="no alternative routes").wait_for()
