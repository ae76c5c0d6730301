"""Issue 23: the page on a laptop (1280×720), a desktop (1920×1080) and a phone (390×844),
in real headless Chromium, fully offline. One server for the module, one page per screen.
Full-page screenshots go to ``test-artifacts/`` and, for the README, to ``docs/images/``.
"""

import re
import shutil

import pytest
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    PROJECT,
    browser_type_launch_args,
    open_page,
    panel_state_reset,
    start_server,
)

pytestmark = pytest.mark.browser
TIMEOUT = 90_000  # [ms] a loaded CI machine builds a page slowly
#: The open sidebar of a phone, at most: the run, the limits, the landing and the schedule
#: open, the other cards collapsed. [px]
PHONE_SIDEBAR_PX = 2000
IMAGES = PROJECT / "docs" / "images"
#: An iPhone's browser identifies itself so (Safari on iOS 17).
PHONE_AGENT = ("Mozilla/5.0 (iPhone; CPU iPhone OS 17_0 like Mac OS X) AppleWebKit/605.1.15 "
               "(KHTML, like Gecko) Version/17.0 Mobile/15E148 Safari/604.1")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = start_server(tmp_path_factory.mktemp("screens"))
    yield srv
    srv.stop()


def screen(browser, server, size, **context):
    return open_page(browser, server, viewport=size, timeout=TIMEOUT, **context)


def finish(opened, name):
    page = opened["page"]
    # the trip plot joins the page once it is shown: drawn before the picture is taken
    page.wait_for_function("() => owm.source(d => 'bow_heave' in d) !== undefined",
                           polling="raf")
    page.wait_for_timeout(500)
    path = ARTIFACTS / f"app_screen_{name}.png"
    page.screenshot(path=str(path), full_page=True)
    IMAGES.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(path, IMAGES / f"app_{name}.png")
    assert opened["blocked"] == [], "the page asked for resources off the machine"
    assert opened["errors"] == []
    opened["context"].close()


def box(page, css):
    return page.locator(css).first.bounding_box()


@pytest.mark.parametrize("size", [(1280, 720), (1920, 1080)], ids=["1280x720", "1920x1080"])
def test_the_window_grid_is_readable_beside_or_below_the_map(browser, server, size):
    """The grid never shrinks to a narrow column: at least 460 px wide, beside the map when
    there is room, below it otherwise; the MSI limits above the data files in the sidebar;
    the route table's "Leg speed" header shown whole."""
    opened = screen(browser, server, size)
    page = opened["page"]
    grid, chart = box(page, ".owm-grid"), box(page, ".owm-map")
    assert grid["width"] >= 460, grid
    if size[0] >= 1920:
        assert grid["y"] < chart["y"] + chart["height"]  # beside the map
    assert box(page, ".owm-msi-out")["y"] < box(page, ".owm-scenario")["y"]
    title = page.locator(".owm-route-table .tabulator-col[tabulator-field='speed_kn'] "
                         ".tabulator-col-title").first
    assert "Leg speed" in title.inner_text()
    assert title.evaluate("e => e.scrollWidth <= e.clientWidth")
    widths = page.evaluate(
        "() => [...document.querySelectorAll('#sidebar .card')].map("
        "c => Math.round(c.getBoundingClientRect().width))")
    if widths:
        assert max(widths) - min(widths) <= 2, widths
    finish(opened, f"{size[0]}x{size[1]}")


def test_a_phone_lays_out_at_its_width_with_the_sidebar_collapsed(browser, server):
    """390×844 phone: the viewport meta tag makes the page 390 px wide (not 980), and the
    sidebar opens collapsed (the header's toggle shows it)."""
    opened = screen(browser, server, (390, 844), is_mobile=True, has_touch=True,
                    user_agent=PHONE_AGENT, device_scale_factor=2)
    page = opened["page"]
    meta = page.locator("meta[name=viewport]").first.get_attribute("content")
    assert "width=device-width" in meta
    assert page.evaluate("() => window.innerWidth") == 390
    sidebar = page.locator("#sidebar")
    assert not sidebar.is_visible() or sidebar.bounding_box()["width"] < 10
    # the main area does not scroll sideways: the map fits the phone's width
    widths = page.evaluate("""() => [document.documentElement.scrollWidth,
        document.querySelector('#main').scrollWidth,
        document.querySelector('#main').clientWidth]""")
    assert widths[0] <= 390 and widths[1] <= widths[2], widths
    chart = box(page, ".owm-map")
    assert chart["x"] >= 0 and chart["x"] + chart["width"] <= 390, chart
    # the page's title wraps in the header instead of running off screen
    title = page.locator("#header .title").first.bounding_box()
    assert title["x"] + title["width"] <= 390, title
    finish(opened, "phone_390x844")


def test_a_phone_sidebar_opens_short_with_the_limits_first(browser, server):
    """On the phone the open sidebar shows the limits, the landing and the schedule; the
    cards changed less (data, route, speed adaptation, export) open with a tap: the sidebar
    is at most PHONE_SIDEBAR_PX tall (it was ~3,000 px)."""
    opened = screen(browser, server, (390, 844), is_mobile=True, has_touch=True,
                    user_agent=PHONE_AGENT, device_scale_factor=2)
    page = opened["page"]
    page.locator("#sidebar-toggle").first.click()
    page.locator(".owm-msi-out input").wait_for(state="visible")
    height = page.evaluate("() => document.querySelector('#sidebar').scrollHeight")
    print(f"phone sidebar open: {height} px")
    assert height <= PHONE_SIDEBAR_PX, height
    assert page.locator(".owm-msi-out input").is_visible()
    assert page.locator(".owm-operation-hours input").is_visible()
    assert not page.locator(".owm-scenario select").is_visible()  # in the collapsed data card
    page.screenshot(path=str(ARTIFACTS / "app_screen_phone_sidebar.png"), full_page=True)
    assert opened["blocked"] == [] and opened["errors"] == []
    opened["context"].close()


def luminance(colour: str) -> float:
    """Relative luminance of a ``#rrggbb`` colour (ITU-R BT.709 weights, no gamma)."""
    r, g, b = (int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5))
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def test_the_map_has_one_hover_tool_with_words_and_its_colour_bars(browser, server):
    """One hover tool on the map (there were eight, up to three tooltips at once), whose
    tooltips show words ("Leg 2: 21 kn", "Depth 14 m", "Port"), never a column's name; the
    depth and MSI colour bars; the leg speeds' colours named under the map."""
    from owm_panel.app.state import DEFAULT_SCENARIO
    from owm_panel.scenario import Scenario

    opened = screen(browser, server, (1600, 1100))
    page = opened["page"]
    found = page.evaluate("""() => {
        const f = owm.figures().find(f => f.toolbar.tools.some(t => t.type == 'PointDrawTool'));
        const hovers = f.toolbar.tools.filter(t => t.type == 'HoverTool');
        const bars = [...f.below, ...f.right, ...f.above, ...f.left].filter(
            m => m.type == 'ColorBar').map(c => c.title);
        const infos = hovers.flatMap(h => h.renderers).map(r => Array.from(
            r.data_source.data.info || ['(no info column)']).map(String));
        const depth = [...f.below, ...f.right].find(m => m.type == 'ColorBar' &&
                                                      m.title == 'Depth [m]');
        const palette = depth ? depth.color_mapper.palette : [];
        return {hovers: hovers.length, tooltips: hovers.map(h => h.tooltips), bars, infos,
                shallow: palette[0], deep: palette[palette.length - 1]};
    }""")
    assert found["hovers"] == 1, found["hovers"]
    assert found["tooltips"] == [[["", "@{info}"]]] or found["tooltips"] == [[["", "@info"]]]
    assert "Depth [m]" in found["bars"] and "MSI [%]" in found["bars"], found["bars"]
    # deep water dark, as on a chart (Bokeh's own Blues run the other way)
    assert luminance(found["deep"]) < luminance(found["shallow"]), found
    words = [w for info in found["infos"] for w in info]
    assert "Port" in words and "Turbine" in words
    assert any(re.fullmatch(r"Depth \d+ m", w) for w in words)
    raw = re.compile(r"lon1|lat1|speed_kn|\bway\b|\bleg\b|nan|\?\?\?|no info column")
    assert not [w for w in words if raw.search(w)]
    sc = Scenario.from_toml(DEFAULT_SCENARIO)
    legs = [f"Leg {i + 1}: {p[2]:g} kn" for i, p in enumerate(sc.route_out[:-1])]
    assert set(legs) <= set(words), legs
    legend = page.evaluate("owm.text('.owm-map-legend')")
    for speed in {p[2] for p in sc.route_out[:-1]}:
        assert f"{speed:g}\u00a0kn" in legend or f"{speed:g} kn" in legend, legend
    # the legend's swatches are the colours the legs are drawn with
    swatches = page.locator(".owm-map-legend span[style]").evaluate_all(
        "els => els.map(e => e.getAttribute('style').split(':')[1].toLowerCase())")
    drawn = page.evaluate("() => Array.from(new Set(owm.legs().data.colour))")
    assert sorted(swatches) == sorted(c.lower() for c in drawn), (swatches, drawn)
    # a real hover over a leg shows its words
    pts = sc.route_out
    mid = ((pts[3][0] + pts[4][0]) / 2, (pts[3][1] + pts[4][1]) / 2)
    page.locator(".owm-map").scroll_into_view_if_needed()
    x, y = page.evaluate(f"owm.pixel(owm.legs(), {mid[0]}, {mid[1]})")
    page.mouse.move(x - 5, y - 5)
    page.mouse.move(x, y, steps=4)
    page.get_by_text(legs[3], exact=True).first.wait_for()
    page.locator(".owm-map").first.screenshot(path=str(ARTIFACTS / "app_map_hover_leg.png"))
    # and over open sea (west of the route), the depth in words
    x, y = page.evaluate("owm.pixel(owm.legs(), 7.55, 55.35)")
    page.mouse.move(x, y, steps=4)
    page.get_by_text(re.compile(r"^Depth \d+ m$")).first.wait_for()
    page.locator(".owm-map").first.screenshot(path=str(ARTIFACTS / "app_map_hover.png"))
    assert opened["blocked"] == [] and opened["errors"] == []
    opened["context"].close()


def test_no_plot_takes_the_mouse_wheel_until_asked(browser, server):
    """Scrolling the page over a plot scrolls the page: no figure of the plan tab opens with
    a wheel tool active (Bokeh's ``active_scroll``); the wheel zoom stays in the toolbar."""
    opened = screen(browser, server, (1600, 1100))
    page = opened["page"]
    page.wait_for_function("() => owm.source(d => 'bow_heave' in d) !== undefined",
                           polling=200)  # the trip panels joined the page
    scroll = page.evaluate(
        "() => owm.figures().map(f => [f.toolbar.active_scroll ? "
        "String(f.toolbar.active_scroll.type || f.toolbar.active_scroll) : 'none', "
        "f.toolbar.tools.some(t => t.type == 'WheelZoomTool')])")
    assert len(scroll) >= 7  # map, window grid, five trip panels
    assert all(active in ("auto", "none") for active, _ in scroll), scroll
    assert any(has for _, has in scroll)
    finish(opened, "1600x1100")
