"""Issue 23, the trip panels in real headless Chromium: readable spacing on one time axis
(item 5, "the trip panels are cramped"), and with speed adaptation on, the speeds the vessel
sails (item 6). One server and one page for the module, tests in file order, fully offline.
Screenshots go to ``test-artifacts/``.
"""

import itertools
import time

import pytest
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    browser_type_launch_args,
    panel_state_reset,
    served_page,
    stays_offline,
)

pytestmark = pytest.mark.browser
TIMEOUT = 90_000  # [ms] a loaded CI machine builds a page slowly

#: Per trip panel on the page, top first: its title, the page boxes [px] of its canvas and its
#: frame (the plotting area), whether its time axis is shown, and its sources' columns.
PANELS = """() => {
  function* walk(v) { yield v; if (v.children) { for (const c of v.children()) yield* walk(c); } }
  const out = [];
  for (const root of Bokeh.index.roots) {
    for (const v of walk(root)) {
      const m = v.model;
      if (m.type != 'Figure' || !m.title || !owmTitles.some(t => m.title.text.startsWith(t)))
        continue;
      const c = v.canvas_view.el.getBoundingClientRect();
      const f = v.frame.bbox;
      out.push({title: m.title.text, top: c.top, bottom: c.bottom, left: c.left,
                frame: {left: c.left + f.left, right: c.left + f.right, top: c.top + f.top,
                        height: f.height},
                time_axis: m.below.some(a => a.visible),
                legend: [...m.right, ...m.center, ...m.left, ...m.above, ...m.below]
                  .filter(l => l.type == 'Legend')
                  .flatMap(l => l.items.map(i => i.label && i.label.value)),
                curves: m.renderers.map(r => r.glyph.y && r.glyph.y.field).filter(f => f)});
    }
  }
  return out.sort((a, b) => a.top - b.top);
}"""
TITLES = ["Bow heave at the transfer point", "Motion sickness incidence", "Significant wave",
          "Swell peak period", "Swell direction", "Speed through the water"]


@pytest.fixture(scope="module")
def app(tmp_path_factory, browser):
    # tall enough for the six panels: a screenshot leaves out canvases below the viewport
    with served_page(tmp_path_factory, browser, "trip", timeout=TIMEOUT,
                     viewport=(1600, 1500)) as opened:
        opened["page"].evaluate(f"window.owmTitles = {TITLES!r}")
        yield opened


@pytest.fixture
def page(app):
    with stays_offline(app) as page:
        yield page


def panels(page, n):
    """The ``n`` trip panels once the trip view's box holds them all (a new layout is laid out
    in steps: its box grows after its panels are drawn)."""
    page.wait_for_function(f"() => ({PANELS})().length == {n}", polling="raf")
    deadline = time.monotonic() + TIMEOUT / 1000
    while True:
        shown = page.evaluate(PANELS)
        box = page.locator(".owm-trip").first.bounding_box()
        if box["y"] + box["height"] >= shown[-1]["bottom"] - 1 or time.monotonic() > deadline:
            return shown
        page.wait_for_timeout(100)


def check_spacing(shown):
    """Panels one under the other without overlap, each with a frame a planner can read, the
    frames' time axes lined up, and the time labels once, under the last panel."""
    for upper, lower in itertools.pairwise(shown):
        assert upper["bottom"] <= lower["top"] + 0.5, (upper["title"], lower["title"])
    assert min(p["frame"]["height"] for p in shown) >= 100
    lefts = [p["frame"]["left"] for p in shown]
    rights = [p["frame"]["right"] for p in shown]
    assert max(lefts) - min(lefts) <= 1 and max(rights) - min(rights) <= 1
    assert [p["time_axis"] for p in shown] == [False] * (len(shown) - 1) + [True]


def test_the_trip_panels_stand_apart_on_one_time_axis(page):
    page.locator(".owm-trip-plot").scroll_into_view_if_needed()
    shown = panels(page, 5)
    assert [p["title"][:12] for p in shown] == [t[:12] for t in TITLES[:5]]
    check_spacing(shown)
    # without speed adaptation there is no speed panel, and the page says why
    page.locator(".owm-trip-speed-note p", has_text="speed adaptation").wait_for()
    page.locator(".owm-trip").first.screenshot(path=str(ARTIFACTS / "app_trip_panels.png"))


def test_with_speed_adaptation_the_speeds_sailed_are_shown(page):
    page.locator(".owm-adapt-enabled input[type=checkbox]").check()
    target = page.locator(".owm-adapt-target input")
    target.fill("12")
    target.press("Enter")
    page.locator(".owm-adapt-apply button").click()
    page.locator(".owm-adapt-summary p", has_text="vs planned speeds").wait_for()
    shown = panels(page, 6)
    speed = shown[-1]
    assert speed["title"].startswith("Speed through the water")
    assert {"through the water", "over ground", "planned (leg)"} <= set(speed["legend"])
    assert {"speed_through_water", "speed_over_ground", "planned_speed"} <= set(speed["curves"])
    check_spacing(shown)
    assert page.evaluate("owm.text('.owm-trip-speed-note')") in ("", None)
    page.locator(".owm-trip").first.screenshot(
        path=str(ARTIFACTS / "app_trip_speed_adapted.png"))
