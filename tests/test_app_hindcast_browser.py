"""Issue 23, item 5: the window view of the 6-month hindcast sample (182 days) in real headless
Chromium, fully offline. Three blocks of 182 day rows made rows of about a pixel and titles
that ran into each other; the view must read: every row of at least :data:`MIN_ROW_PX`, its
labels apart, and a click must still open a trip of the clicked day. Measured on the canvas
through BokehJS's public model and scale API (``owm.pixel``), as the other browser tests do.
"""

import itertools

import pandas as pd
import pytest
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    browser_type_launch_args,
    panel_state_reset,
    served_page,
)

from owm_panel.app.state import SAMPLE_DIR

pytestmark = pytest.mark.browser
TIMEOUT = 120_000  # [ms] the hindcast's first run and a loaded machine
#: The smallest readable row: a label of the axes' 11 px font with room around it. [px]
MIN_ROW_PX = 18
CELLS = "owm.source(d => 'colour' in d && 'x0' in d && 'y1' in d)"


@pytest.fixture(scope="module")
def page(tmp_path_factory, browser):
    with served_page(tmp_path_factory, browser, "hindcast",
                     args=[str(SAMPLE_DIR / "horns_rev3_hindcast.toml")], server_timeout=180.0,
                     timeout=TIMEOUT) as opened:
        yield opened


def test_the_hindcast_reads_with_rows_of_a_readable_height(page):
    """Every cell at least MIN_ROW_PX tall, the row labels (y ticks) at least a label's
    height apart, the counts written in the cells smaller than the cells."""
    p = page["page"]
    p.locator(".owm-grid").scroll_into_view_if_needed()
    heights = p.evaluate(f"""() => {{
        const s = {CELLS}, d = s.data;
        return Array.from(d.x0, (x, i) => Math.abs(owm.pixel(s, x, d.y1[i])[1]
                                                   - owm.pixel(s, x, d.y0[i])[1]));
    }}""")
    assert len(heights) >= 182
    assert min(heights) >= MIN_ROW_PX, min(heights)
    ticks = p.evaluate(f"""() => {{
        const s = {CELLS};
        const f = owm.figures().find(f => f.renderers.some(r => r.data_source === s));
        const ys = Array.from(f.left[0].ticker.ticks, y => owm.pixel(s, 0.5, y)[1]);
        return [ys.sort((a, b) => a - b), f.left[0].major_label_text_font_size];
    }}""")
    ys, font = ticks
    assert len(ys) >= 26  # a label per week of the 26 weeks
    font_px = float(font.rstrip("ptx")) * (4 / 3 if font.endswith("pt") else 1)
    assert min(b - a for a, b in itertools.pairwise(ys)) >= font_px + 2
    # no text written on the plot is taller than the rows it sits in
    sizes = p.evaluate("""() => owm.figures().flatMap(f => f.renderers).filter(
        r => r.glyph && r.glyph.type == 'Text').map(r => String(r.glyph.text_font_size.value
        || r.glyph.text_font_size))""")
    for size in sizes:
        px = float(size.rstrip("ptx")) * (4 / 3 if size.endswith("pt") else 1)
        assert px + 2 <= min(heights), (size, min(heights))
    p.locator(".owm-windows").first.screenshot(path=str(ARTIFACTS / "app_hindcast_windows.png"))
    assert page["blocked"] == [] and page["errors"] == []


def test_a_click_on_a_day_opens_a_trip_of_that_day(page):
    """A click on Wed 14 Nov 2018 selects a trip departing that day (its first feasible one
    when one is: the "why" then says feasible) and outlines that day."""
    p = page["page"]
    day = pd.Timestamp("2018-11-14")
    week, weekday = (day - pd.Timestamp("2018-10-01")).days // 7, day.weekday()  # 1 Oct: Mon
    cells = p.evaluate(f"() => [owm.column({CELLS}, 'date'), owm.column({CELLS}, 'text')]")
    texts = dict(zip(cells[0].split("|"), cells[1].split("|"), strict=True))
    shown = texts[day.strftime("%a %d %b %Y")]
    x, y = p.evaluate(f"owm.pixel({CELLS}, {weekday + 0.5}, {-week - 0.5})")
    p.mouse.click(x, y)
    p.locator(".owm-trip-title h3", has_text=day.strftime("%a %d %b %Y")).wait_for()
    why = p.evaluate("owm.text('.owm-why')")
    assert why.startswith("feasible") == (not shown.startswith("0 of")), (shown, why)
    p.wait_for_function(f"""() => {{ const d = {CELLS}.data;
        const i = Array.from(d.date).indexOf({day.strftime("%a %d %b %Y")!r});
        return d.edge[i] == '#000000'; }}""", polling=200)
    p.screenshot(path=str(ARTIFACTS / "app_hindcast_page.png"), full_page=True)
    assert page["blocked"] == [] and page["errors"] == []
