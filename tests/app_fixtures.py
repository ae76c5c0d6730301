"""Shared pieces of the served-app and browser tests (import the fixtures you use).

- Debian's chromium at /usr/bin/chromium, driven by pytest-playwright; a missing browser fails
  the tests (never skips them).
- :func:`start_server` runs a real ``owm-panel serve --no-show`` (or ``panel serve``) on a free
  loopback port in a subprocess and returns its address and process.
- :func:`watch_offline` routes a browser context so that every request off the machine is
  aborted and recorded; the tests fail if one was attempted.
"""

import contextlib
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run"]
LOOPBACK = re.compile(r"^(?:https?|wss?)://(?:127\.0\.0\.1|localhost|\[::1\])(?::\d+)?(?:/|$)")
#: Where screenshots and measured figures go (gitignored).
ARTIFACTS = PROJECT / "test-artifacts"


def require_chromium() -> Path:
    if not CHROMIUM.is_file():
        raise FileNotFoundError(
            f"{CHROMIUM} is missing: install Debian's chromium (apt-get install -y chromium); "
            "the browser tests fail rather than skip without it")
    return CHROMIUM


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args):
    """pytest-playwright's launch options, pointed at Debian's chromium."""
    return {**browser_type_launch_args, "executable_path": str(require_chromium()),
            "args": LAUNCH_ARGS}


@pytest.fixture(autouse=True)
def panel_state_reset():
    """Leave no Panel server, cache or session state behind (app.md)."""
    yield
    if "panel" in sys.modules:
        import panel as pn

        pn.state.kill_all_servers()
        pn.state.clear_caches()
        pn.state.reset()


@dataclass
class AppServer:
    """A served app in a subprocess."""

    url: str
    process: subprocess.Popen
    log: Path
    output: list = field(default_factory=list)

    def rss_mb(self) -> float:
        """Resident memory of the server process. [MB]"""
        with open(f"/proc/{self.process.pid}/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
        raise RuntimeError("no VmRSS line")

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(5)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(url: str) -> bool:
    """Whether the server accepts connections. A TCP connection, not a page request: an HTTP
    GET would open a session no browser ever shows (Bokeh discards it ~30 s later, collecting
    garbage in the middle of the tests' timings), and the first browser page would not be
    the server's first session, as it is when ``owm-panel serve`` opens the browser."""
    import socket
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    try:
        socket.create_connection((parts.hostname, parts.port), timeout=5.0).close()
    except OSError:
        return False
    return True


def start_server(tmp_path: Path, *, how="owm-panel", args=(), timeout=90.0) -> AppServer:
    """Start the app on a free loopback port and wait until it accepts connections."""
    log = tmp_path / f"server-{how}.log"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    bin_dir = Path(sys.executable).parent
    if how == "owm-panel":
        cmd = [str(bin_dir / "owm-panel"), "serve", "--no-show", "--port", "0", *args]
        port = None
    else:
        port = _free_port()
        # through the interpreter: a venv need not have Panel's console script
        cmd = [sys.executable, "-m", "panel", "serve",
               str(PROJECT / "owm_panel" / "app" / "main.py"), "--address", "127.0.0.1",
               "--port", str(port),
               "--allow-websocket-origin", f"127.0.0.1:{port}", *args]
    out = open(log, "w", encoding="utf-8")  # stays open: the process writes to it
    proc = subprocess.Popen(cmd, cwd=PROJECT, stdout=out, stderr=subprocess.STDOUT, env=env)
    deadline = time.monotonic() + timeout
    url = None
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}: {log.read_text()}")
        text = log.read_text(encoding="utf-8")
        if how == "owm-panel":
            m = re.search(r"owm_panel app at (http://127\.0\.0\.1:\d+/)", text)
            url = m.group(1) if m else None
        else:
            url = f"http://127.0.0.1:{port}/main" if "Bokeh app running" in text else None
        if url and _listening(url):
            return AppServer(url=url, process=proc, log=log)
        time.sleep(0.3)
    proc.kill()
    raise TimeoutError(f"server did not answer within {timeout} s: {log.read_text()}")


#: Every URL that is not on this machine (the browser's own data:, blob:, about: and file:
#: URLs are local too). Matched by Playwright's driver, so that loopback requests never make a
#: round trip through the test process.
OFF_MACHINE = re.compile(
    r"^(?!(?:https?|wss?)://(?:127\.0\.0\.1|localhost|\[::1\])(?::\d+)?(?:/|$))"
    r"(?!(?:data|blob|about|file):)")


def watch_offline(context) -> list:
    """Abort every request of ``context`` that leaves the machine; return the list of them."""
    blocked = []

    def route(r):
        blocked.append(r.request.url)
        r.abort()

    context.route(OFF_MACHINE, route)
    return blocked


BOKEH_JS = r"""
(() => {
  const all = () => [...Bokeh.documents[0].all_models];
  function* walk(v) { yield v; if (v.children) { for (const c of v.children()) yield* walk(c); } }
  const viewOf = (model) => {
    for (const root of Bokeh.index.roots) {
      for (const v of walk(root)) { if (v.model === model) return v; }
    }
    return null;
  };
  // The figures on the page: those with a view among the page's roots. (A replaced plot's
  // models stay in the browser's document until BokehJS recomputes it, 30 s after the last
  // patch: its recompute_timeout.)
  const figures = () => {
    const out = [];
    for (const root of Bokeh.index.roots) {
      for (const v of walk(root)) { if (v.model.type == 'Figure') out.push(v.model); }
    }
    return out;
  };
  const figureOf = (src) => figures().find(f => f.renderers.some(r => r.data_source === src));
  // the source that a figure on the page draws now
  const source = (test) => {
    for (const f of figures()) {
      for (const r of f.renderers) {
        const s = r.data_source;
        if (s && s.type == 'ColumnDataSource' && test(s.data)) return s;
      }
    }
    return undefined;
  };
  // Page coordinates of data point (x, y) of the figure that draws `src`.
  const pixel = (src, x, y) => {
    const v = viewOf(figureOf(src));
    const rect = v.canvas_view.el.getBoundingClientRect();
    return [rect.left + v.frame.x_scale.compute(x), rect.top + v.frame.y_scale.compute(y)];
  };
  // An element by CSS selector through every open shadow root (Bokeh renders in them).
  const deep = (root, css) => {
    const hit = root.querySelector(css);
    if (hit) return hit;
    for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) { const r = deep(el.shadowRoot, css); if (r) return r; }
    }
    return null;
  };
  const text = (css) => {  // the visible text, without the shadow root's <style> elements
    const e = deep(document, css);
    if (!e) return null;
    const nodes = [...(e.shadowRoot || e).childNodes].filter(n => n.nodeName !== 'STYLE');
    return nodes.map(n => n.textContent).join(' ').replace(/\s+/g, ' ').trim();
  };
  window.owm = {
    all, figures, source, pixel, text,
    grid: () => source(d => 'colour' in d && 'block' in d),
    waypoints: () => figures().flatMap(f => f.toolbar.tools).find(
        t => t.type == 'PointDrawTool').renderers[0].data_source,
    legs: () => source(d => 'lon1' in d && 'speed_kn' in d),
    track: () => source(d => 'lon1' in d && 'msi' in d),
    marks: () => source(d => 'what' in d),
    column: (src, name) => Array.from(src.data[name]).map(String).join('|'),
  };
  return true;
})()
"""


def write_log_csv(log, path: Path) -> Path:
    """A motion log dataset (e.g. ``validation.synthetic_log``) as the documented CSV."""
    import numpy as np

    times = np.datetime_as_string(log["time"].values, unit="ms")
    rows = ["time,lon,lat,heave_m,roll_deg,pitch_deg,heading_deg"]
    rows += [f"{t},{x:.6f},{y:.6f},{z:.6f},{r:.6f},{p:.6f},{h:.3f}" for t, x, y, z, r, p, h in zip(
        times, *(log[k].values for k in ("lon", "lat", "heave", "roll", "pitch", "heading")),
        strict=True)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def phase_max(trips, name, code):
    """Per trip, the largest ``name`` over the steps of phase ``code`` (−inf if none)."""
    import numpy as np

    inside = trips["phase"].values == code
    return np.where(inside, trips[name].values, -np.inf).max(axis=1)


def expected_summary(res, msi_out):
    """The two counts the page's summary line must show for results ``res`` judged at an MSI
    sail-out limit ``msi_out`` (the other limits at the sample's 0.60 m and 50 %)."""
    t = res.trips
    feasible = ((phase_max(t, "msi", 0) <= msi_out) & (phase_max(t, "bow_heave", 1) <= 0.6)
                & (phase_max(t, "msi", 2) <= 50.0))
    g = res.grid.sel(hour=list(range(6, 13)))  # the departure hours, the grid's columns
    hours = ((g["bow_heave_site"] <= 0.6) & (g["msi_max_out"] <= msi_out)).values
    return (f"{int(feasible.sum())} of {feasible.size} departures feasible",
            f"window grid: {int(hours.sum())} of {hours.size} hours workable")


def open_page(browser, server, *, viewport=(1600, 1100), timeout=90_000, **context):
    """A page of ``server`` in a new offline context, once its results are shown, with the
    ``owm`` helpers of :data:`BOKEH_JS`. Returns ``{"page", "context", "blocked", "errors"}``
    (requests off the machine that were aborted, and the page's JavaScript errors);
    ``context``: more options of ``browser.new_context`` (a phone's user agent, touch)."""
    width, height = viewport
    context = browser.new_context(viewport={"width": width, "height": height}, **context)
    blocked = watch_offline(context)
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(e.stack or str(e)))
    page.set_default_timeout(timeout)
    page.goto(server.url)
    page.locator(".owm-summary p", has_text="departures feasible").wait_for()
    page.evaluate(BOKEH_JS)
    ARTIFACTS.mkdir(exist_ok=True)
    return {"page": page, "context": context, "blocked": blocked, "errors": errors}


@contextlib.contextmanager
def served_page(tmp_path_factory, browser, name: str, *, args=(), server_timeout=90.0,
                timeout=90_000, viewport=(1600, 1100), **context):
    """A server of its own (``owm-panel serve`` with ``args``, its log in a temporary folder
    ``name``) and one page of it (:func:`open_page`), for a module's tests; both closed at the
    end. ``server_timeout`` [s]: until the server listens; ``timeout`` [ms]: the page's."""
    server = start_server(tmp_path_factory.mktemp(name), args=args, timeout=server_timeout)
    try:
        opened = open_page(browser, server, timeout=timeout, viewport=viewport, **context)
    except BaseException:
        server.stop()
        raise
    try:
        yield {**opened, "server": server}
    finally:
        opened["context"].close()
        server.stop()


@contextlib.contextmanager
def stays_offline(opened, *, no_traceback=False):
    """The page of :func:`open_page` while a test uses it: the test fails if the page asked
    for anything off the machine meanwhile, or raised a JavaScript error; with
    ``no_traceback``, also if the server (``opened["server"]``) logged a traceback meanwhile
    (an error nobody saw)."""
    before = len(opened["blocked"])
    log = opened["server"].log if no_traceback else None
    start = len(log.read_text(encoding="utf-8")) if log else 0
    yield opened["page"]
    assert opened["blocked"][before:] == [], "the page asked for resources off the machine"
    assert opened["errors"] == [], opened["errors"][:3]
    if log:
        logged = log.read_text(encoding="utf-8")[start:]
        assert "Traceback" not in logged, logged
