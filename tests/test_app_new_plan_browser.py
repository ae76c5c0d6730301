"""The data card's new plan and a constant-depth scenario in real headless Chromium, offline.

The server reads a temporary data folder holding the shipped NORA3 sample and a plan of
``[data] depth = 20`` made by ``owm-panel new`` from it. One page, in file order: the
constant-depth plan chosen in the scenario chooser opens and runs (the map says "constant
depth 20 m"); then a port and a site clicked on the map and "New plan" give the results of
that plan. Expected values come from the same plans run in this process. Screenshots go to
``test-artifacts/``.
"""

import shutil

import pytest
import test_app_modes_browser as modes
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    BOKEH_JS,
    browser_type_launch_args,
    panel_state_reset,
    phase_max,
    served_page,
)
from playwright.sync_api import expect
from test_app_modes_browser import choose_scenario, status, wait_run

from owm_panel.scenario import Scenario, new_scenario, run, write_new_scenario

pytestmark = pytest.mark.browser
TIMEOUT = 90_000  # [ms] a loaded CI machine builds a page slowly
PORT, SITE = (0.850, 52.973), (1.380, 53.270)  # the Dudgeon port and turbine
NEW_SITE = (1.300, 53.200)  # the turbine clicked for the new plan: at sea, inside the map
#: The module's page, checked as the modes' page is: nothing asked off the machine, no page
#: error, no traceback in the server's log.
offline_page = modes.offline_page


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory, shared_data):
    root = tmp_path_factory.mktemp("new_plan_browser")
    nora3 = next((shared_data / "metocean").glob("NORA3_*.csv"))
    shutil.copy(nora3, root / nora3.name)
    write_new_scenario(root / "depth_plan.toml", [root / nora3.name], port=PORT, site=SITE,
                       depth=20.0)
    return root


@pytest.fixture(scope="module")
def app(tmp_path_factory, browser, data_dir):
    with served_page(tmp_path_factory, browser, "new_plan_server",
                     args=["--data-dir", str(data_dir)], timeout=TIMEOUT) as opened:
        yield opened


def summary_of(trips) -> str:
    feasible = ((phase_max(trips, "msi", 0) <= 25.0) & (phase_max(trips, "bow_heave", 1) <= 0.6)
                & (phase_max(trips, "msi", 2) <= 50.0))
    return f"{int(feasible.sum())} of {feasible.size} departures feasible"


#: The map's title (the figure with the PointDraw tool).
MAP_TITLE = ("() => { const f = owm.figures().find(f => f.toolbar.tools.some("
             "t => t.type == 'PointDrawTool')); return f && f.title ? f.title.text : ''; }")


def wait_title(page, words):
    page.wait_for_function(f"() => ({MAP_TITLE})().includes({words!r})", polling=200,
                           timeout=TIMEOUT)


def click_map(page, lon, lat):
    x, y = page.evaluate(f"owm.pixel(owm.waypoints(), {lon}, {lat})")
    page.mouse.click(x, y)


def test_a_constant_depth_scenario_opens_from_the_chooser_and_runs(offline_page, data_dir):
    page = offline_page
    expected = summary_of(run(Scenario.from_toml(data_dir / "depth_plan.toml")).trips)
    before = status(page)
    choose_scenario(page, "depth_plan.toml")
    wait_run(page, before)
    page.locator(".owm-summary p", has_text=expected).wait_for(timeout=TIMEOUT)
    wait_title(page, "constant depth 20 m")
    assert page.locator(".owm-depth input").input_value() == "20"
    page.locator(".owm-assumed p", has_text="a constant depth of 20 m").wait_for()
    # no bathymetry: no depth mesh or depth bar on the map, and its legend line says why
    page.locator(".owm-map-legend", has_text="a constant depth of 20 m everywhere").wait_for()
    page.evaluate(BOKEH_JS)  # the map was drawn anew for the new scenario
    bars = page.evaluate("""() => {
        const f = owm.figures().find(f => f.toolbar.tools.some(t => t.type == 'PointDrawTool'));
        return [f.renderers.filter(r => r.glyph.type == 'QuadMesh' || r.glyph.type == 'Quad'
                                        || r.glyph.type == 'Image').length,
                [...f.below, ...f.right].filter(m => m.type == 'ColorBar').map(c => c.title)];
    }""")
    assert bars[0] == 0 and "Depth [m]" not in bars[1], bars
    assert "water level 0 m" in page.evaluate("owm.text('.owm-assumed')")
    page.locator(".owm-map").first.screenshot(path=str(ARTIFACTS / "app_depth_map.png"))


def test_a_port_and_a_site_clicked_on_the_map_make_a_new_plan_that_runs(offline_page,
                                                                       data_dir):
    page = offline_page
    page.locator(".owm-new-card .card-header").first.click()  # the card opens collapsed
    chooser = page.locator(".owm-new-metocean select")
    chooser.wait_for()
    chooser.select_option(label=next(t for t in chooser.locator("option").all_inner_texts()
                                     if "NORA3_" in t))
    page.locator(".owm-new-pick button", has_text="port").click()
    wait_title(page, "click the new plan's port")
    page.locator(".owm-map").scroll_into_view_if_needed()
    port_box, site_box = (page.locator(f".owm-new-{n} input") for n in ("port", "site"))
    old = port_box.input_value()
    click_map(page, *PORT)
    expect(port_box).not_to_have_value(old, timeout=TIMEOUT)
    wait_title(page, "click the new plan's site")  # asked for next, the map redrawn
    old = site_box.input_value()
    click_map(page, *NEW_SITE)
    expect(site_box).not_to_have_value(old, timeout=TIMEOUT)
    port = tuple(float(v) for v in port_box.input_value().split(","))
    site = tuple(float(v) for v in site_box.input_value().split(","))
    assert port == pytest.approx(PORT, abs=0.01) and site == pytest.approx(NEW_SITE, abs=0.01)
    # the plan of the clicked points, made and run here
    made = new_scenario([next(data_dir.glob("NORA3_*.csv"))], port=port, site=site,
                        depth=20.0, folder=data_dir)
    trips = run(made.scenario).trips
    before = status(page)
    page.locator(".owm-new-plan button").click()
    wait_run(page, before)
    page.locator(".owm-summary p", has_text=summary_of(trips)).wait_for(timeout=TIMEOUT)
    # the map draws the new route (its waypoints, around the land of the harbour)
    want = [round(p[0], 5) for p in made.scenario.route_out]
    page.wait_for_function(
        "want => { const s = owm.waypoints(); return s && Array.from(s.data.lon).length == "
        "want.length && Array.from(s.data.lon).every((v, i) => Math.abs(v - want[i]) < 1e-4); }",
        arg=want, polling=200, timeout=TIMEOUT)
    page.locator(".owm-new-findings li", has_text="Route:").first.wait_for()
    page.locator(".owm-new-download").first.wait_for()
    assert page.evaluate("owm.text('.owm-new-error')") in (None, "")
    page.locator(".owm-new-card").first.screenshot(path=str(ARTIFACTS / "app_new_plan_card.png"))
    page.locator(".owm-map").first.screenshot(path=str(ARTIFACTS / "app_new_plan_map.png"))
