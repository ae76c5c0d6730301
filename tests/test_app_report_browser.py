"""Issue 23: the print-ready one-page report, in real headless Chromium, fully offline.

Chromium's own PDF of the report (``page.pdf()``, the print path of the browser's print
dialog) is one A4 page holding the go/no-go of each day and the selected trip's title; the
app's "Print / PDF" button opens that report in a tab, which asks for the print dialog once
its plots are drawn.
"""

import asyncio
import concurrent.futures
import io
import re

import pytest
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    browser_type_launch_args,
    open_page,
    panel_state_reset,
    start_server,
    watch_offline,
)
from pypdf import PdfReader

from owm_panel.app.state import PlanState
from owm_panel.app.state.words import day_lines

pytestmark = pytest.mark.browser
TIMEOUT = 90_000  # [ms]
#: A4 in PDF points (210 × 297 mm at 72 pt per 25.4 mm).
A4_PT = (210 / 25.4 * 72, 297 / 25.4 * 72)
#: Every figure of the page drawn: one BokehJS root view per embedded figure.
DRAWN = ("() => window.Bokeh && Bokeh.index && Bokeh.index.roots.length >= "
         "document.querySelectorAll('.owm-figure').length && "
         "document.querySelectorAll('.owm-figure').length > 0")
#: Records the print dialog's opening instead of opening it (a headless browser has none).
PRINT_STUB = "window.print = () => { window.owmPrinted = (window.owmPrinted || 0) + 1; };"


def squeeze(text: str) -> str:
    return re.sub(r"\s+", "", text)


def pdf_pages(data: bytes):
    reader = PdfReader(io.BytesIO(data))
    return [(float(p.mediabox.width), float(p.mediabox.height), p.extract_text())
            for p in reader.pages]


def assert_one_a4_page(data: bytes, *texts: str):
    pages = pdf_pages(data)
    assert len(pages) == 1, f"{len(pages)} pages"
    width, height, text = pages[0]
    assert width == pytest.approx(A4_PT[0], abs=1.5) and height == pytest.approx(A4_PT[1],
                                                                                  abs=1.5)
    for t in texts:
        assert squeeze(t) in squeeze(text), (t, text[:2000])


@pytest.fixture(scope="module")
def planned():
    state = PlanState()
    with concurrent.futures.ThreadPoolExecutor(1) as pool:  # a fresh loop in another thread
        assert pool.submit(asyncio.run, state.run()).result(), state.error
    return state


def test_the_report_prints_on_one_a4_page_with_the_days_and_the_trip(browser, planned,
                                                                       tmp_path):
    """The exported report opened from its file, offline: an ``@media print`` rule, the
    screen-only part hidden in print, and Chromium's PDF one A4 page with every day's
    go/no-go line and the selected trip's title (its local time too)."""
    from owm_panel.app.views import build_report

    text = build_report(planned)
    assert "@media print" in text and re.search(r"@page\s*\{[^}]*A4", text)
    path = tmp_path / "report.html"
    path.write_text(text, encoding="utf-8")
    context = browser.new_context()
    blocked = watch_offline(context)
    page = context.new_page()
    page.set_default_timeout(TIMEOUT)
    page.goto(path.as_uri())
    page.wait_for_function(DRAWN)
    page.emulate_media(media="print")
    assert not page.locator(".owm-print-button").is_visible()
    data = page.pdf(prefer_css_page_size=True, print_background=True)
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "report.pdf").write_bytes(data)
    title = page.locator(".owm-report-trip").inner_text()
    assert title.startswith("Trip departing ") and " UTC (" in title and "CET)" in title
    lines = day_lines(planned.evaluated, zone="Europe/Copenhagen")
    assert_one_a4_page(data, title, *(line.split(":", 1)[1].strip() for line in lines),
                       *(line.split(":", 1)[0] for line in lines))
    assert blocked == []
    context.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = start_server(tmp_path_factory.mktemp("report"))
    yield srv
    srv.stop()


def test_print_button_opens_the_report_for_the_print_dialog(browser, server):
    """"Print / PDF" in the Export card: a new tab with the report of the plan on screen (the
    trip title the page shows, with its local time), which asks for the print dialog once its
    plots are drawn; its PDF is one A4 page."""
    opened = open_page(browser, server, timeout=TIMEOUT)
    page, context = opened["page"], opened["context"]
    context.add_init_script(PRINT_STUB)
    shown = page.locator(".owm-trip-title h3", has_text="Trip departing").text_content().strip()
    with context.expect_page(timeout=TIMEOUT) as popup:
        page.locator(".owm-print button").click()
    tab = popup.value
    tab.set_default_timeout(TIMEOUT)
    tab.locator(".owm-report-trip").wait_for()
    tab.wait_for_function(DRAWN)
    tab.wait_for_function("() => window.owmPrinted === 1")
    assert tab.locator(".owm-report-trip").text_content().strip() == shown
    data = tab.pdf(prefer_css_page_size=True, print_background=True)
    assert_one_a4_page(data, shown)
    assert " UTC (" in shown and "CET)" in shown  # the local time beside UTC
    tab.screenshot(path=str(ARTIFACTS / "report_tab.png"), full_page=True)
    assert opened["blocked"] == [] and opened["errors"] == []
    context.close()
