"""Entry point of the planning app: ``create_app`` (one page per session) and ``serve``.

Start it with ``owm-panel serve [SCENARIO] [--port N] [--no-show] [--data-dir DIR]`` or with
``panel serve owm_panel/app/main.py --args [SCENARIO] [--data-dir DIR]``. With no scenario it
opens the Horns Rev 3 forecast sample. The page needs nothing from the internet: Panel and Bokeh
serve their JavaScript from the app's own static route, the template (Bootstrap) loads no web
fonts, and the map is drawn from the shipped bathymetry and coastline (no tiles).

This is the only module that calls ``pn.extension()``; it marks the page ``.servable()`` only
when Panel serves the file.

Memory: the package does not tune the interpreter or the allocator; how to run a long-lived
server is a deployment note in ``docs/app.md``. With ``OWM_PANEL_MEMORY_REPORT=1`` in its
environment the server prints one line after each burst of discarded sessions, once they
are freed (``_collect_later`` says why a collection is run then)::

    owm_panel memory: RSS 312.4 MB; live sessions 0; run cache 2 runs 8.3 MB

(what the load test compares its measurements with).
"""

from __future__ import annotations

import argparse
import gc
import os
import socket
import sys
import threading
import weakref

import numpy as np
import panel as pn
from panel.io.resources import LOCAL_DIST

from owm_panel.app.state import (
    MAX_LOG_BYTES,
    MAX_UPLOAD_BYTES,
    WARM_UP_WAIT_S,
    AdaptationState,
    PlanState,
    RouteChoiceState,
    ValidationState,
    cached_runs,
    start_warm_up,
)
from owm_panel.app.state.new_plan import NewPlanState
from owm_panel.app.views import (
    AdaptationView,
    ComparisonView,
    Controls,
    ExportView,
    MapView,
    RouteChoiceView,
    StaleNotice,
    TripView,
    ValidationView,
    WhyView,
    WindowsView,
)
from owm_panel.errors import OwmError

__all__ = ["create_app", "serve"]

#: Sidebar cards a phone opens collapsed (the limits, the landing and the schedule stay open).
PHONE_COLLAPSED_CARDS = ("Data", "Route and speeds", "Speed adaptation", "Export")
#: A phone's header: the page's title on two lines, a size smaller (Panel's is one line).
PHONE_TITLE_CSS = ("#header .title { white-space: normal; font-size: 1.15em; "
                   "line-height: 1.3em; }")
#: Environment variables read when the app is started by ``panel serve`` without ``--args``.
ENV_SCENARIO, ENV_DATA_DIR = "OWM_PANEL_SCENARIO", "OWM_PANEL_DATA_DIR"
#: Set (non-empty) in the server's environment: one memory line per discarded session.
ENV_MEMORY_REPORT = "OWM_PANEL_MEMORY_REPORT"
#: Largest websocket message the server accepts: a scenario upload with room to spare, or a
#: motion log (base64 adds a third). [bytes]
WEBSOCKET_MAX_MESSAGE_BYTES = max(16 * MAX_UPLOAD_BYTES, 2 * MAX_LOG_BYTES)


def create_app(scenario_path=None, *, data_dir=None) -> pn.template.BootstrapTemplate:
    """The planning page of one session.

    Parameters
    ----------
    scenario_path : path, optional
        Scenario TOML file under the data folder or the shipped samples (default: the Horns
        Rev 3 forecast sample).
    data_dir : path, optional
        The folder the session may read besides the shipped samples (default: the samples).

    Returns
    -------
    panel.template.BootstrapTemplate
        The page; ``.app_state`` is its :class:`~owm_panel.app.state.PlanState`.
    """
    # The template's design from the start: components drawn with its stylesheets are not
    # sent new ones on their first update (which re-rendered the sidebar once after a page
    # opened, and lost a table edit made then).
    # global_loading_spinner: Panel's spinner over the page from its first paint until the
    # document is drawn (the blank second before the results show)
    pn.extension("tabulator", notifications=False, design="bootstrap",
                 global_loading_spinner=True)
    state = PlanState(data_dir=data_dir, scenario_path=scenario_path)
    _SESSION_STATES.add(state)
    # One render per change: hold the document's events. New columns of the plots' sources
    # change no model of the page's graph; only a change that draws new plots freezes the
    # graph, so that Bokeh walks the page's models once at its end, not once per plot.
    state.batch = lambda *, structural=False: pn.io.hold(freeze=structural)
    # A plan another session already ran is drawn with its results from the start; a
    # server's first page waits for the warm-up run (blocking the server's loop only then).
    served = pn.state.curdoc is not None and pn.state.curdoc.session_context is not None
    if served:
        _local_stylesheets(pn.state.curdoc)
    state.run_cached(wait_s=WARM_UP_WAIT_S if served else 0.0)
    new_plan = NewPlanState(state)  # the data card's new plan; its port and site clicked on the map
    controls = Controls(state, new_plan=new_plan)
    adaptation = AdaptationState(state)
    routes, validation = RouteChoiceState(state), ValidationState(state)
    # A phone lays the page out at its own width (the viewport meta tag) and opens with the
    # sidebar collapsed (its toggle in the header shows it).
    agent = (pn.state.headers or {}).get("User-Agent", "") if served else ""
    phone = "Mobi" in agent
    sidebar = [controls, AdaptationView(state, adaptation), ExportView(state)]
    if phone:  # the limits, landing and schedule open; the cards changed less, a tap away
        for card in pn.Column(*sidebar).select(pn.Card):
            card.collapsed = card.collapsed or card.title in PHONE_COLLAPSED_CARDS
    page = pn.template.BootstrapTemplate(
        title="owm_panel: crew transfer weather windows from vessel motions",
        sidebar=sidebar,
        sidebar_width=400, meta_viewport="width=device-width, initial-scale=1",
        collapsed_sidebar=phone,
        header_background="#0b3d5c",
        # none: the header's spinner restyles itself on and off around every callback; runs
        # show the progress bar and status
        busy_indicator=None)
    if phone:  # the page's title wraps in the header, smaller, instead of running off screen
        page.config.raw_css.append(PHONE_TITLE_CSS)
    trip = TripView(state)
    # Served, the trip plot (below the fold; almost half of the page's Bokeh models) joins
    # the page once it is shown, so that the results above it appear sooner.
    trip_slot = pn.Column(trip if not served else pn.pane.Markdown(
        "### Trip\nDrawing the selected trip…", css_classes=["owm-trip-pending"]),
        sizing_mode="stretch_width")
    # The window grid beside the map where the screen is wide enough for both, else below it
    # (a flex box that wraps), never squeezed into a narrow column.
    plan = pn.Column(
        # a phone: the map's narrow frame in a column of the screen's width (no sideways
        # scroll)
        pn.FlexBox(pn.Column(MapView(state, picker=new_plan, compact=phone), WhyView(state),
                             **({"sizing_mode": "stretch_width"} if phone else {"width": 700})),
                   pn.Column(WindowsView(state), sizing_mode="stretch_width",
                             min_width=None if phone else 460,
                             styles={"flex": "1 1 100%" if phone else "1 1 460px"}),
                   flex_wrap="wrap", sizing_mode="stretch_width"),
        trip_slot, sizing_mode="stretch_width")
    page.main.append(_first_results_pending(state))
    page.main.append(StaleNotice(state))
    page.main.append(_tabs(("Plan", plan),
                           ("Comparison with Hs thresholds", ComparisonView(state)),
                           ("Route choice", RouteChoiceView(state, routes)),
                           ("Validation", ValidationView(state, validation)),
                           # a phone: the tab titles wrap to a second line, not off screen
                           stylesheets=[".bk-headers-wrapper { flex-wrap: wrap; }"]
                           if phone else []))

    def first_run():
        # Start the first simulation once the page is shown, never in the page's construction.
        pn.state.execute(state.run)

    def auto_run(*events):
        if state.auto_run:
            pn.state.execute(state.run)

    def show_trip():
        trip_slot.objects = [trip]

    if served:  # outside a server (a notebook, a test) runs are started explicitly
        pn.state.onload(show_trip)
        state.param.watch(auto_run, ["generation"])
        if state.stale:
            pn.state.onload(first_run)
        pn.state.on_session_destroyed(_collect_later)
    page.app_state = state
    page.app_parts = {"adaptation": adaptation, "routes": routes, "validation": validation,
                      "new_plan": new_plan}
    return page


def _local_stylesheets(doc) -> None:
    """Panel's stylesheets from this server, also in a session Bokeh makes anew.

    Panel gives a page's components its stylesheets at the server's address when it renders
    the page for its session (the template variable ``dist_url``), and at its CDN's otherwise.
    A browser that connects after its session was discarded as unused (a slow machine: more
    than the server's unused-session lifetime between page and websocket) is given a new
    session, for which no page is rendered: offline, its stylesheets would not load. Set as
    Panel's own page sets it, which overrides it when it does render the page.
    """
    rel = pn.state.rel_path
    doc.template_variables.setdefault("dist_url", f"{rel}/{LOCAL_DIST}" if rel else LOCAL_DIST)


def _tabs(first, *others, stylesheets=()) -> pn.Tabs:
    """Tabs: the first (the plan) always in the page, each other one only while it is shown:
    its view is taken out of its slot (its Bokeh models released) when another tab is chosen
    and put back when its own is.

    Fewer models in the page make every change cheaper. Panel's ``Tabs(dynamic=True)`` also
    leaves hidden tabs out, but keeps their models detached and still updates them: a Markdown
    pane updated while detached gets its stylesheets at Panel's CDN address, which the browser
    then fetches when the tab is drawn again (offline, those requests fail).
    """
    slots = {i: pn.Column(sizing_mode="stretch_width") for i in range(1, len(others) + 1)}
    widget = pn.Tabs(first, *((name, slots[i]) for i, (name, _) in enumerate(others, 1)),
                     sizing_mode="stretch_width", css_classes=["owm-tabs"],
                     stylesheets=list(stylesheets))

    def show(event):
        for i, (_, view) in enumerate(others, 1):
            slot = slots[i]
            if i == event.new:
                slot.objects = [view]
            elif slot.objects:
                slot.objects = []

    widget.param.watch(show, ["active"])
    return widget


def _first_results_pending(state: PlanState) -> pn.Row:
    """A spinner where the results will show, until the page's first results arrive (a plan
    that no session has run yet); gone with them, or with an error that says why none came."""
    def waiting(evaluated, error):
        return evaluated is None and not error

    args = (state.param.evaluated, state.param.error)
    return pn.Row(pn.indicators.LoadingSpinner(value=pn.bind(waiting, *args), size=28,
                                               color="primary", name=""),
                  pn.pane.Markdown("Simulating the plan: the first results appear here."),
                  visible=pn.bind(waiting, *args), css_classes=["owm-loading"],
                  sizing_mode="stretch_width")


#: The plan state of every session not yet freed (a weak set: it holds none of them).
_SESSION_STATES = weakref.WeakSet()


def _arrays_nbytes(datasets) -> int:
    """Bytes of the arrays of some xarray datasets, each memory block counted once (views
    and shared variables are not counted twice)."""
    seen, total = set(), 0
    for ds in datasets:
        for var in ds.variables.values():
            data = var.data
            if isinstance(data, np.ndarray):
                while isinstance(data.base, np.ndarray):
                    data = data.base
                if id(data) in seen:
                    continue
                seen.add(id(data))
            total += data.nbytes
    return total


def run_cache_nbytes() -> tuple[int, int]:
    """``(runs, bytes)``: the runs in the shared run cache (kept for every session, by design)
    and the bytes of their arrays."""
    outs = cached_runs()
    datasets = []
    for out in outs:
        datasets += [d for d in (out.trips, out.grid, *out.maxima, out.trip_maxima,
                                 out.calibration, out.baseline, out.baseline_maxima)
                     if d is not None]
    return len(outs), _arrays_nbytes(datasets)


def _rss_mb() -> float:
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def memory_report() -> str:
    """One line on the server's memory (see the module docstring): resident size [MB], the
    sessions not yet freed and the shared run cache (runs, MB of arrays)."""
    runs, nbytes = run_cache_nbytes()
    return (f"owm_panel memory: RSS {_rss_mb():.1f} MB; live sessions {len(_SESSION_STATES)}; "
            f"run cache {runs} runs {nbytes / 2**20:.1f} MB")


#: Seconds from the last discarded session to the collection that frees it: one collection
#: (it holds the server's loop for a moment) after the sessions a closing team discards.
COLLECT_DELAY_S = 5.0
_collection = {"handle": None}
_collection_lock = threading.Lock()


def _collect_later(session_context):
    """Free a discarded session's page once Bokeh and Panel have dropped its document.

    The page's object graph is cyclic (Bokeh models, Panel views and HoloViews plots refer to
    each other), so reference counting alone never frees it. Bokeh's own session-destroy
    handler runs a collection for that reason; Panel's replacement of it does not, and an idle
    server may not run a full collection of its own for hours. One ``gc.collect()``
    :data:`COLLECT_DELAY_S` after the last of a burst of discards (each discard moves it
    later), outside the document lock, frees them; with :data:`ENV_MEMORY_REPORT` set the
    server then prints its memory line.
    """
    from tornado.ioloop import IOLoop

    loop = IOLoop.current()

    def collect():
        with _collection_lock:
            _collection["handle"] = None
        gc.collect()
        if os.environ.get(ENV_MEMORY_REPORT):
            print(memory_report(), flush=True)

    with _collection_lock:
        if _collection["handle"] is not None:
            loop.remove_timeout(_collection["handle"])
        _collection["handle"] = loop.call_later(COLLECT_DELAY_S, collect)


def _free_port(address: str) -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((address, 0))
        return s.getsockname()[1]


def serve(scenario_path=None, *, port=5006, address="127.0.0.1", show=True, data_dir=None,
          check_unused_sessions_ms=None, unused_session_lifetime_ms=None, allow_hosts=()):
    """Serve the app until interrupted (``owm-panel serve``).

    Parameters
    ----------
    scenario_path : path, optional
        Scenario to open in every new session (default: the forecast sample).
    port : int
        TCP port; 0 picks a free one. The address is printed once listening.
    address : str
        Interface to listen on; the loopback by default. Serving to a team on another
        interface exposes only the data folder and the shipped samples (see
        :class:`~owm_panel.app.state.DataFolder`).
    show : bool
        Open a browser tab.
    data_dir : path, optional
        The folder sessions may read besides the shipped samples.
    check_unused_sessions_ms, unused_session_lifetime_ms : int, optional
        How often the server looks for sessions whose browser has gone, and how long such a
        session lingers before it is discarded with its plan and results [ms] (Bokeh's
        defaults, 17 s and 15 s, when omitted).
    allow_hosts : iterable of str
        Host names served besides the loopback ones and ``address`` (a deliberate deployment:
        the names its users type); any other ``Host`` is refused (:mod:`.hosts`).

    How to run a server for days is a deployment note in ``docs/app.md``.
    """
    # Fails early, in the terminal, on a scenario or folder that cannot be opened; simulates
    # the opening plan once in the background (the command line started it already).
    start_warm_up(scenario_path, data_dir=data_dir)
    from .hosts import HostCheck, allowed_hosts, websocket_origins

    port = _free_port(address) if not port else int(port)
    names = allowed_hosts(address, allow_hosts)
    try:
        server = pn.serve(
            lambda: create_app(scenario_path, data_dir=data_dir), port=port, address=address,
            websocket_origin=websocket_origins(names, port), show=show, start=False,
            verbose=False, title="owm_panel", auth_provider=HostCheck(names),
            websocket_max_message_size=WEBSOCKET_MAX_MESSAGE_BYTES,
            **{k: int(v) for k, v in (
                ("check_unused_sessions_milliseconds", check_unused_sessions_ms),
                ("unused_session_lifetime_milliseconds", unused_session_lifetime_ms))
               if v is not None})
    except OSError as exc:  # the port is taken, the address is not this machine's
        raise OwmError(f"serve --port {port} --address {address}: cannot listen there "
                       f"({exc.strerror or exc}); expected a free port on an interface of this "
                       "machine (--port 0 picks a free one)") from None
    print(f"owm_panel app at http://{address}:{server.port}/", flush=True)
    server.start()
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        pass
    return 0


def _arguments(argv):
    p = argparse.ArgumentParser(prog="owm_panel.app.main", add_help=False)
    p.add_argument("scenario", nargs="?", default=os.environ.get(ENV_SCENARIO) or None)
    p.add_argument("--data-dir", default=os.environ.get(ENV_DATA_DIR) or None)
    args, _ = p.parse_known_args(argv)
    return args


if pn.state.served:
    _args = _arguments(sys.argv[1:])
    create_app(_args.scenario, data_dir=_args.data_dir).servable()
