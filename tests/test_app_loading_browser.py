"""Issue 23: a loading indicator from the page's first paint until its first results, in real
headless Chromium, offline; and the spinner where the results will show while a plan no
session has run yet is simulated."""

import pytest
from app_fixtures import (  # noqa: F401  (fixtures)
    ARTIFACTS,
    BOKEH_JS,
    PROJECT,
    browser_type_launch_args,
    panel_state_reset,
    start_server,
    watch_offline,
)

TIMEOUT = 90_000  # [ms]
#: At the first paint (DOMContentLoaded, before BokehJS has drawn anything): whether Panel's
#: page-wide spinner is shown and whether any Bokeh document exists yet; and when the spinner
#: went (a class change of the body).
WATCH_JS = r"""
window.owmLoading = {atStart: null, drawnAtStart: null, goneAt: null};
document.addEventListener('DOMContentLoaded', () => {
  const body = document.body;
  const spinner = getComputedStyle(body, '::before');
  window.owmLoading.atStart = body.classList.contains('pn-loading')
      && spinner.content !== 'none' && spinner.display !== 'none';
  window.owmLoading.drawnAtStart = !!(window.Bokeh && Bokeh.documents
                                      && Bokeh.documents.length);
  new MutationObserver(() => {
    if (!body.classList.contains('pn-loading') && window.owmLoading.goneAt === null) {
      window.owmLoading.goneAt = performance.now();
    }
  }).observe(body, {attributes: true, attributeFilter: ['class']});
});
"""


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    srv = start_server(tmp_path_factory.mktemp("loading"))
    yield srv
    srv.stop()


@pytest.mark.browser
def test_a_loading_indicator_shows_until_the_first_results(browser, server):
    """Right after ``goto`` the page shows Panel's loading spinner and has drawn no plot; once
    the window grid has its data the spinner is gone (no element of it left visible)."""
    context = browser.new_context(viewport={"width": 1600, "height": 1100})
    blocked = watch_offline(context)
    context.add_init_script(WATCH_JS)
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.set_default_timeout(TIMEOUT)
    page.goto(server.url, wait_until="domcontentloaded")
    page.wait_for_function("() => window.owmLoading.atStart !== null")
    start = page.evaluate("() => window.owmLoading")
    assert start["atStart"] is True, start
    assert start["drawnAtStart"] is False, start
    page.locator(".owm-summary p", has_text="departures feasible").wait_for()
    page.evaluate(BOKEH_JS)
    page.wait_for_function("() => owm.grid() && owm.grid().data.colour.length > 0")
    page.wait_for_function("() => !document.body.classList.contains('pn-loading')")
    assert page.evaluate("() => window.owmLoading.goneAt") is not None
    assert page.locator(".owm-loading").count() == 0 or not page.locator(
        ".owm-loading").first.is_visible()
    ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(ARTIFACTS / "app_loaded.png"))
    assert blocked == [], blocked
    assert errors == []
    context.close()


def test_the_first_results_pending_spinner_follows_the_results(tmp_path):
    """Outside a server (no warm-up, no automatic run) a plan no session has run opens
    without results: the spinner row where they will show is visible and spinning; with the
    results it is gone, and an error (no results coming) hides it too."""
    import asyncio
    import concurrent.futures

    import panel as pn

    from owm_panel.app.main import create_app

    samples = PROJECT / "sample_data"
    text = (samples / "horns_rev3_forecast.toml").read_text(encoding="utf-8")
    for name in ("horns_rev3_forecast.nc", "horns_rev3_bathymetry.nc", "demo_ctv.nc"):
        text = text.replace(f'"{name}"', f'"{(samples / name).as_posix()}"')
    # a job length of its own: no run of this process has this plan in the shared cache
    (tmp_path / "plan.toml").write_text(text.replace("operation_hours = 6.0",
                                                     "operation_hours = 5.75"))
    page = create_app(tmp_path / "plan.toml", data_dir=tmp_path)
    state = page.app_state
    row = next(o for o in pn.Column(*page.main).select(pn.Row)
               if "owm-loading" in o.css_classes)
    spinner = next(iter(row.select(pn.indicators.LoadingSpinner)))
    assert state.evaluated is None and row.visible and spinner.value
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        assert pool.submit(asyncio.run, state.run()).result(), state.error
    assert state.evaluated is not None and not row.visible and not spinner.value
    state.param.update(evaluated=None, error="no results: the plan failed")
    assert not row.visible


@pytest.mark.browser
def test_a_page_that_connects_late_is_drawn_offline(browser, tmp_path, monkeypatch):
    """A slow machine: the page's BokehJS arrives after the server has discarded the page's
    session as unused (lifetime 1 s here, 15 s by default), so the page connects to a session
    Bokeh makes anew, for which Panel renders no page. Its components still take their
    stylesheets from this server: nothing is asked off the machine (15 requests to Panel's
    CDN before), and the results are drawn."""
    from owm_panel.app.main import ENV_MEMORY_REPORT

    monkeypatch.setenv(ENV_MEMORY_REPORT, "1")  # a line when a session is discarded
    srv = start_server(tmp_path, args=["--check-unused-sessions", "500",
                                       "--unused-session-lifetime", "1000"])
    context = browser.new_context(viewport={"width": 1600, "height": 1100})
    try:
        blocked = watch_offline(context)
        delayed = []

        def late(route):
            if not delayed:  # the first BokehJS file, past the session's lifetime
                delayed.append(route.request.url)
                page.wait_for_timeout(4_000)
            route.continue_()

        context.route("**/static/js/bokeh.min.js*", late)
        page = context.new_page()
        errors = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.set_default_timeout(TIMEOUT)
        page.goto(srv.url)
        page.locator(".owm-summary p", has_text="departures feasible").wait_for()
        page.wait_for_timeout(1_000)  # stylesheets of the last updates
        assert delayed, "BokehJS was not delayed"
        # the page's first session was discarded before the page connected
        assert "owm_panel memory:" in srv.log.read_text(encoding="utf-8")
        assert blocked == [], blocked
        assert errors == []
    finally:
        context.close()
        srv.stop()
