"""Issue 23: every mode the sidebar offers, in every tab, in real headless Chromium; refused
changes shown where the planner looks. One server and one page for the module, tests in file
order (each on the state the previous left), fully offline (``offline_page``). Expected values
come from runs of the same plan in this process, never from the app. Screenshots of each mode
go to ``test-artifacts/``.
"""

import time

import numpy as np
import pytest
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    browser_type_launch_args,
    panel_state_reset,
    served_page,
    stays_offline,
)

from owm_panel import windows
from owm_panel.app.state import DEFAULT_SCENARIO
from owm_panel.scenario import Scenario, run

pytestmark = pytest.mark.browser
RUN_TIMEOUT = 240_000  # [ms] a 20-member ensemble run on a loaded 2-core machine
TIMEOUT = 90_000  # [ms] a loaded CI machine builds a page slowly
MEMBERS = 20


@pytest.fixture(scope="module")
def app(tmp_path_factory, browser):
    with served_page(tmp_path_factory, browser, "modes", timeout=TIMEOUT) as opened:
        yield opened


@pytest.fixture
def offline_page(app):
    """The module's page; the test fails if it requested anything off the machine, if the
    page raised, or if the server logged a traceback meanwhile (an error nobody saw)."""
    with stays_offline(app, no_traceback=True) as page:
        yield page


def choose_scenario(page, ending):
    """Choose the scenario whose chooser label ends with ``ending`` (its file name)."""
    chooser = page.locator(".owm-scenario select")
    label = next(t for t in chooser.locator("option").all_inner_texts() if t.endswith(ending))
    chooser.select_option(label=label)


def field(page, label):
    """The input of the sidebar widget labelled ``label``."""
    return page.locator(".bk-input-group", has_text=label).locator("input").first


def enter(page, label, value):
    box = field(page, label)
    box.fill(str(value))
    box.press("Enter")


def status(page):
    return page.evaluate("owm.text('.owm-status')") or ""


def wait_run(page, before, timeout=RUN_TIMEOUT):
    """Wait until the status line differs from ``before`` and no run is going on."""
    page.wait_for_function(
        "old => { const s = owm.text('.owm-status'); return s && s !== old "
        "&& !s.includes('running') && !s.includes('⏳'); }", arg=before, timeout=timeout,
        polling=200)
    page.locator(".owm-run button:not([disabled])").wait_for(timeout=timeout)


def shot(page, css, name):
    page.locator(css).first.screenshot(path=str(ARTIFACTS / f"app_{name}.png"))


def tab(page, name):
    page.locator(".owm-tabs .bk-tab", has_text=name).click()


@pytest.fixture(scope="module")
def ensemble():
    """The forecast with 20 synthetic members, run in this process."""
    sc = Scenario.from_toml(DEFAULT_SCENARIO)
    sc.ensemble_members = MEMBERS
    trips = run(sc).trips
    feasible = [windows.evaluate_trips(trips.isel(member=k), sc.criteria())["feasible"].values
                for k in range(MEMBERS)]
    return np.mean(feasible, axis=0)  # share of the members in which each trip is feasible


def test_comparison_tab_says_when_the_probability_does_not_apply(offline_page):
    """Deterministic data: the comparison tab says why there is no probability of success."""
    page = offline_page
    tab(page, "Comparison")
    page.locator(".owm-probability-note", has_text="ensemble members").wait_for()


def test_ensemble_mode_run_ends_with_its_results(offline_page, ensemble):
    """20 members: the run ends (never stuck at "running…"), no error, and the "why" gives
    the selected trip's probability of success, as computed here from the same members."""
    page = offline_page
    tab(page, "Plan")
    before = status(page)
    enter(page, "Ensemble members", MEMBERS)
    wait_run(page, before)
    assert "trips simulated" in status(page), status(page)
    assert not page.locator(".owm-error").is_visible()
    first = f"feasible in {ensemble[0]:.0%} of {MEMBERS} members"
    page.locator(".owm-why p", has_text=first).wait_for()
    shot(page, "body", "ensemble_plan")


def test_ensemble_mode_work_duration_step(offline_page, app):
    """A work-duration step with members: the look-ahead of work durations does not fail
    (no traceback in the server's log: ``offline_page``) and the run is shown."""
    page = offline_page
    tab(page, "Plan")
    before = status(page)
    enter(page, "Work at the turbine", "3.5")
    wait_run(page, before)
    assert "states new" in status(page), status(page)
    time.sleep(1.0)  # the look-ahead runs after the results are shown
    page.locator(".owm-why p", has_text=f"of {MEMBERS} members").wait_for()
    assert not page.locator(".owm-error").is_visible()
    assert "look-ahead of work durations failed" not in app["server"].log.read_text("utf-8")


def test_adaptation_with_members_says_why_it_does_not_apply(offline_page):
    """Speed adaptation with ensemble members: refused in words, in the page."""
    page = offline_page
    page.locator(".owm-adapt-enabled input[type=checkbox]").check()
    page.locator(".owm-adapt-apply button").click()
    page.locator(".owm-error", has_text="deterministic").wait_for(timeout=RUN_TIMEOUT)
    page.locator(".owm-adapt-enabled input[type=checkbox]").uncheck()
    page.locator(".owm-adapt-apply button").click()
    before = status(page)
    enter(page, "Ensemble members", 0)
    wait_run(page, before)
    page.locator(".owm-why p").first.wait_for()
    assert "members" not in page.locator(".owm-why p").first.inner_text()


def column(page, source, name):
    return page.evaluate(f"owm.column(owm.{source}(), {name!r})")


def test_a_job_too_long_is_refused_next_to_its_box_and_over_the_results(offline_page):
    """A 6.5 h job (3.45 h of transits, 9 h at sea): refused in words next to the work box
    and over the results, which are marked as those of the previous plan; a job that fits
    clears both."""
    page = offline_page
    sc = Scenario.from_toml(DEFAULT_SCENARIO)
    out, back = sc.routes()
    total = (out.duration + back.duration) / 3600.0 + 6.5
    words = f"a 6.5 h job makes the trip {total:.1f} h, over the 9 h at sea"
    enter(page, "Work at the turbine", "6.5")
    page.locator(".owm-schedule-refusal", has_text=words).wait_for()
    page.locator(".owm-stale", has_text="previous plan").filter(has_text=words).wait_for()
    page.locator(".owm-schedule-refusal").scroll_into_view_if_needed()
    shot(page, "body", "refused_work")
    before = status(page)
    enter(page, "Work at the turbine", "3")
    wait_run(page, before)
    page.locator(".owm-stale").wait_for(state="hidden")
    assert not page.locator(".owm-schedule-refusal").is_visible()


def test_a_refused_drag_leaves_the_planned_route_on_the_map(offline_page):
    """A waypoint dragged so far west that the trip exceeds the time at sea: the map shows
    the planned route again (never the refused one), the route card says why, no run."""
    page = offline_page
    lon = [float(v) for v in column(page, "waypoints", "lon").split("|")]
    lat = [float(v) for v in column(page, "waypoints", "lat").split("|")]
    legs = column(page, "legs", "lon1")
    why = page.evaluate("owm.text('.owm-why')")
    page.locator(".owm-map").scroll_into_view_if_needed()
    x0, y0 = page.evaluate(f"owm.pixel(owm.waypoints(), {lon[1]}, {lat[1]})")
    x1, y1 = page.evaluate(f"owm.pixel(owm.waypoints(), {lon[1] - 0.75}, {lat[1]})")
    refused = page.locator(".owm-route-refusal", has_text="this route makes the trip")
    for _ in range(2):  # headless Chromium sometimes loses the first gesture on the map
        page.mouse.move(x0, y0)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(x0 + (x1 - x0) * k / 10, y0 + (y1 - y0) * k / 10)
        page.mouse.up()
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and not refused.is_visible():
            page.wait_for_timeout(100)
        if refused.is_visible():
            break
    assert refused.is_visible(), "two drags of the waypoint were not refused"
    page.wait_for_function(  # the planned waypoints drawn again
        "want => { const w = owm.waypoints(); return w && w.data.lon.length == want.length "
        "&& want.every((v, i) => Math.abs(w.data.lon[i] - v) < 1e-9); }", arg=lon,
        polling=200)
    assert column(page, "legs", "lon1") == legs
    assert "running" not in status(page) and page.evaluate("owm.text('.owm-why')") == why
    shot(page, "body", "refused_drag")


def test_the_data_card_follows_the_scenario_switch(offline_page):
    """Switching to the hindcast scenario, on the page that has taken every change above and
    shown the Comparison tab: the metocean chooser shows the hindcast file, the file the
    results come from (it kept the forecast's); and the re-drawn page asks for nothing off
    the machine (it fetched Panel's stylesheets from its CDN when hidden tabs were updated
    while detached)."""
    page = offline_page
    tab(page, "Comparison")
    tab(page, "Plan")
    sc = Scenario.from_toml(DEFAULT_SCENARIO.with_name("horns_rev3_hindcast.toml"))
    want = [sc.path(p).name for p in sc.metocean]
    before = status(page)
    choose_scenario(page, "horns_rev3_hindcast.toml")
    wait_run(page, before)
    metocean = page.locator(".bk-input-group", has_text="Metocean data").locator("select")
    shown = metocean.first.evaluate("s => [...s.selectedOptions].map(o => o.textContent)")
    assert [s.split("/")[-1] for s in shown] == want, shown
    tab(page, "Comparison")  # drawn again after the switch
    page.locator(".owm-calibration", has_text="Comparison with Hs thresholds").wait_for()
    page.wait_for_load_state("networkidle")
    tab(page, "Plan")


def test_route_choice_mode_shows_the_candidates(offline_page):
    """The route-choice sample: its candidate routes on the map and the route-choice tab ready
    to compare them (screenshots of the mode)."""
    page = offline_page
    before = status(page)
    chooser = page.locator(".owm-scenario select")
    label = next(t for t in chooser.locator("option").all_inner_texts()
                 if t.endswith("route_choice.toml"))
    chooser.select_option(label=label)
    wait_run(page, before)
    page.wait_for_function("() => owm.source(d => 'info' in d && d.info.length > 0 && "
                           "String(d.info[0]).startsWith('Alternative route')) !== undefined",
                           polling=200)
    shot(page, "body", "route_choice_plan")
    tab(page, "Route choice")
    page.locator(".owm-routes-run button").wait_for()
    shot(page, "body", "route_choice_tab")
