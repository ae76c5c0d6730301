r"""Thin Panel views of a :class:`~owm_panel.app.state.PlanState`.

Each view is a ``pn.viewable.Viewer`` that lays out widgets made *from* the state's parameters
(``from_param``; bound to ``obj.param.x``, never to values) and the plain Bokeh figures of
:mod:`owm_panel.app.plots`. Views hold no plan logic: a click, a drag or a widget change calls
one state method or sets one parameter. Panes carry ``css_classes`` (``owm-…``) so that tests and
stylesheets can find them inside Bokeh's shadow DOM.

One way of updating plots, for the whole app: each plot is a Bokeh figure drawn once in a
``pn.pane.Bokeh``, and a change replaces the ``ColumnDataSource.data`` of the layers it moves
(the plot classes' ``update``/``show_*`` methods), under ``pn.io.hold`` (the views' watchers
are :func:`~owm_panel.app.panes.held`; a run's results are published in one ``state.batch``,
:func:`owm_panel.app.main.create_app`). New columns change no model of the page's graph, so a
change costs what its data cost; a plot of another shape (more days, another bathymetry,
speed adaptation on) is a new figure in the same pane. Why not HoloViews streams on
``DynamicMap``\ s, as before issue 23: each update of a HoloViews plot recomputed its ranges
and froze the document, and Bokeh re-walks every model of the page at the end of a freeze:
two thirds of a grid click's server time (docs/performance.md).
"""

from __future__ import annotations

import html
import io
import re

import numpy as np
import pandas as pd
import panel as pn
import param

from .. import windows
from ..errors import OwmError
from . import plots
from .new_plan_view import NewPlanView, picked_points
from .panes import FigurePane, held
from .report import build_report  # re-exported: the report's home is report.py
from .state import MAX_UPLOAD_BYTES, PlanState
from .state.words import site_zone, trip_title
from .study_views import AdaptationView, RouteChoiceView, ValidationView

__all__ = ["AdaptationView", "ComparisonView", "Controls", "ExportView", "MapView",
           "RouteChoiceView", "StaleNotice", "TripView", "ValidationView", "WhyView", "WindowsView",
           "build_report"]

_MSI_NOTE = ("`seed` is the paper's acceleration 0.798·2·√m4 (its eq. 10) and reproduces its "
             "thresholds; `mean_abs` (√(2/π)·√m4, the mean absolute vertical acceleration) is "
             "the physical reading of O'Hanlon & McCauley; `rms` is √m4.")


def _slug(text: str) -> str:
    """A file-name stem from a plan's title: whole words only (at most about 80 characters)."""
    slug = re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()
    if len(slug) > 80:
        slug = slug[:81].rsplit("_", 1)[0]
    return slug or "plan"


# --------------------------------------------------------------------------------------------
# Map
# --------------------------------------------------------------------------------------------
class MapView(pn.viewable.Viewer):
    """Bathymetry, coastline, port and turbine, the route coloured by leg speed (drag the
    waypoints), the selected trip's track coloured by MSI and the vessel at the cursor time;
    the depth's colour bar below it, the MSI's at its right, the leg speeds' colours in a
    line under it, and one hover tool that names what is under the pointer in words."""

    compact = param.Boolean(default=False, doc=(
        "A narrow map (a phone): its frame fits a 390 px screen"))

    #: Frame width of the map [px]: a desktop's, and a phone's (390 px less the page's
    #: margins, the latitude axis and the MSI colour bar; the toolbar above the map).
    FRAME_WIDTH, COMPACT_FRAME_WIDTH = 520, 210

    def __init__(self, state: PlanState, *, picker=None, **params):
        super().__init__(**params)
        self.state = state
        self._shown = None
        # the new plan's card (NewPlanState): while its ``pick`` is the port or the site, a
        # click sets that point (picker.tap) instead of adding a waypoint
        self._picker = picker
        self._pane = FigurePane(self._new_map(), css="owm-map", stretch=False)
        sc = state.scenario
        self._legend = pn.pane.HTML(pn.bind(self._speed_legend, sc.param.route_out,
                                            sc.param.route_back, sc.param.depth),
                                    css_classes=["owm-map-legend"], margin=(0, 10))
        state.param.watch(self._on_selection, ["trip", "cursor_time", "failure_point"])
        sc.param.watch(self._on_route, ["route_out", "route_back", "bathymetry", "depth"])
        sc.param.watch(self._on_alternatives, ["route_alternatives"])
        if picker is not None:
            picker.param.watch(self._on_route, ["pick"])
            picker.param.watch(self._on_picked, ["port", "site"])

    def _new_map(self):
        """A new figure for the scenario's bathymetry (or constant depth), showing the route,
        the selection and the new plan's points as they are."""
        st = self.state
        sc = st.scenario
        route = [list(p) for p in sc.route_out]
        self._shown = [(float(p[0]), float(p[1])) for p in route]
        picking = self._picker is not None and self._picker.pick != "route"
        bathymetry = st.bathymetry()
        lon = np.array([p[0] for p in route] or [0.0, 1.0])
        lat = np.array([p[1] for p in route] or [0.0, 1.0])
        if bathymetry is not None:
            lon, lat = bathymetry["longitude"].values, bathymetry["latitude"].values
        else:  # a constant depth: the route and some sea around it
            pad = 0.15 * max(np.ptp(lon), np.ptp(lat), 0.1)
            lon, lat = np.r_[lon.min() - pad, lon.max() + pad], np.r_[lat.min() - pad,
                                                                    lat.max() + pad]
        xlim, ylim = (float(lon.min()), float(lon.max())), (float(lat.min()), float(lat.max()))
        # equal distances on both axes at the mean latitude, as fixed frame sizes
        width = self.COMPACT_FRAME_WIDTH if self.compact else self.FRAME_WIDTH
        height = int(width * (ylim[1] - ylim[0]) / max(xlim[1] - xlim[0], 1e-9)
                     / np.cos(np.deg2rad(np.mean(ylim))))
        self._map = plots.MapPlot(
            route, back=sc.route_back, alternatives=sc.route_alternatives,
            bathymetry=bathymetry, coastline=st.coastline(), xlim=xlim, ylim=ylim,
            frame_width=width, frame_height=min(max(height, 200), 700),
            title=self._title(st.depth_text(), picking), add=not picking,
            compact=self.compact)
        self._drawn = (None, None, None)  # (trip, position, failure) shown
        self._on_selection()
        if self._picker is not None:
            self._on_picked()
            self._map.on_tap(self._on_tap)
        self._map.on_draw(self._on_draw)
        return self._map.figure

    def _title(self, depth: str, picking: bool) -> str:
        """The map's title: what it shows and what a click or a drag does; on a phone short
        enough for its narrow frame."""
        if picking:
            what = f"click the new plan's {self._picker.pick}"
            return f"Route: {what}" if self.compact else f"Route and trip ({what})"
        if self.compact:
            return f"Route and trip, {depth}" if depth else "Route and trip (drag the white points)"
        return (f"Route and trip, {depth} (drag the waypoints; a click adds one)" if depth
                else "Route and selected trip (drag the white waypoints; a click adds one)")

    @held
    def _on_picked(self, *events):
        self._map.show_new_plan(picked_points(self._picker.port, self._picker.site))

    def _on_tap(self, x=None, y=None):
        if x is not None and y is not None and self._picker is not None:
            self._picker.tap(x, y)

    @staticmethod
    def _speed_legend(route_out, route_back, depth):
        """The leg speeds of the route and their colours on the map, in one line, and what
        the sea's colour means (a bathymetry's depth, or none for a constant depth)."""
        speeds = sorted({float(p[2]) for pts in (route_out[:-1], (route_back or [])[:-1])
                         for p in pts})
        swatches = " ".join(
            f"<span style='color:{c}'>▬</span>&nbsp;{v:g}&nbsp;kn"
            for v, c in zip(speeds, plots.leg_colours(speeds), strict=True))
        sea = ("sea: its depth (bar below)" if depth is None else
               f"a constant depth of {depth:g} m everywhere (no bathymetry)")
        return (f"<small>Route colours, by leg speed: {swatches}. Track: its MSI (bar at the "
                f"right); {sea}.</small>")

    @held
    def _on_selection(self, *events):
        """Draw what changed of the selection: the track, the vessel, the first failure."""
        st = self.state
        now = (st.trip, st.vessel_at(st.cursor_time), st.failure_point)
        trip, position, failure = self._drawn
        if now[0] is not trip:
            self._map.show_trip(now[0])
        if now[1] != position:
            self._map.show_vessel(now[1])
        if now[2] != failure:
            self._map.show_failure(now[2])
        self._drawn = now

    @held
    def _on_draw(self, lon, lat):
        moved = list(zip(map(float, lon), map(float, lat), strict=True))
        if moved == self._shown:
            return  # the route drawn (by this view, or a drag back to where it was)
        self._shown = moved
        if not self.state.move_waypoints(lon, lat):
            self._show_route()  # refused: put the points back

    def _show_route(self):
        sc = self.state.scenario
        self._shown = [(float(p[0]), float(p[1])) for p in sc.route_out]
        self._map.show_route(sc.route_out, back=sc.route_back)

    @held
    def _on_route(self, *events):
        if any(e.name in ("bathymetry", "depth", "pick") for e in events):
            self._pane.object = self._new_map()
        else:
            self._show_route()

    @held
    def _on_alternatives(self, *events):
        self._map.show_alternatives(self.state.scenario.route_alternatives)

    def __panel__(self):
        return pn.Column(self._pane, self._legend, margin=0)


# --------------------------------------------------------------------------------------------
# Window grid (Figure 10)
# --------------------------------------------------------------------------------------------
class WindowsView(pn.viewable.Viewer):
    """The seed's Figure 10: bow heave at the site, max MSI out, max MSI back, per day and
    departure hour, green within the limits, red above, night shaded; click a cell to select
    that departure. Only the hours at which trips depart are columns. A plan of more than
    :data:`~owm_panel.app.plots.CALENDAR_AFTER_DAYS` days (a season's hindcast) is drawn as a
    calendar instead: a cell per day, weeks as rows, coloured by the share of its departures
    that are feasible; a click selects the day's first feasible trip."""

    CALENDAR_AFTER_DAYS = plots.CALENDAR_AFTER_DAYS

    def __init__(self, state: PlanState, **params):
        super().__init__(**params)
        self.state = state
        st = state
        self._drawn_shape = self._shape(self._columns(st.grid))
        self._drawn_grid = st.grid is not None
        self._legend = pn.pane.Markdown(self._legend_text(), sizing_mode="stretch_width",
                                        css_classes=["owm-grid-legend"])
        self._pane = FigurePane(self._plot(), css="owm-grid")
        st.param.watch(self._on_change, ["grid", "verdict", "evaluated"])
        summary = pn.pane.Markdown(pn.bind(self._summary, st.param.evaluated, st.param.grid),
                                   css_classes=["owm-summary"], sizing_mode="stretch_width")
        # a season has a line per day: they scroll in a box of a few lines
        days = pn.pane.Markdown(pn.bind(lambda *_: st.go_no_go(), st.param.evaluated),
                                css_classes=["owm-days"], sizing_mode="stretch_width",
                                styles={"max-height": "11em", "overflow-y": "auto"})
        self._layout = pn.Column(days, summary, self._legend, self._pane,
                                 css_classes=["owm-windows"], sizing_mode="stretch_width")

    def _hours(self):
        sc = self.state.scenario
        return sorted(float(h) for h in sc.departure_hours)

    def _shape(self, columns):
        """Days, the departure hours shown and the form (grid or calendar) of the grid's
        departure columns (:meth:`_columns`): they fix the plot's size and axes when it is
        drawn."""
        grid, sc = self.state.grid, self.state.scenario
        if grid is not None:
            days = grid.sizes["date"]
            hours = columns["hour"].values
        else:
            days = (sc.end - sc.start).days + 1
            hours = [h for h in sc.window_hours() if h in self._hours()] or sc.window_hours()
        form = "calendar" if days > self.CALENDAR_AFTER_DAYS else "grid"
        return days, tuple(int(h) for h in hours), form

    def _legend_text(self):
        hours = self._drawn_shape[1]
        span = windows.departure_span(hours)
        if self._drawn_shape[2] == "calendar":
            c = plots.CALENDAR_COLOURS
            return (f"<span style='color:{c['all']}'>■</span> every departure feasible "
                    f"<span style='color:{c['most']}'>■</span> more than half "
                    f"<span style='color:{c['some']}'>■</span> some "
                    f"<span style='color:{c['none']}'>■</span> none "
                    f"<span style='color:{c['no data']}'>■</span> no data; each day counts its "
                    f"departures {span} UTC. Click a day to select its first feasible trip.")
        return (f"<span style='color:{plots.GRID_COLOURS['ok']}'>■</span> within the limit "
                f"<span style='color:{plots.GRID_COLOURS['exceeded']}'>■</span> above it "
                f"<span style='color:{plots.GRID_COLOURS['no data']}'>■</span> no data; darker "
                f"at night at the site. Columns: the departure hours {span} UTC (trips depart "
                "at no other hour). Click a cell to select the trip departing then.")

    def _selected(self):
        grid, verdict = self.state.grid, self.state.verdict
        if grid is not None and verdict:
            dep = pd.Timestamp(verdict["departure"])
            day = (dep.normalize() - pd.Timestamp(grid["date"].values[0])).days
            if 0 <= day < grid.sizes["date"]:
                return day, dep.hour
        return None

    def _shown(self):
        """What the plot shows: the grid (or, as a calendar, the judged trips) and the
        selected cell (or departure)."""
        st = self.state
        if self._drawn_shape[2] == "calendar":
            verdict = st.verdict
            return st.evaluated, (np.datetime64(pd.Timestamp(verdict["departure"]), "ns")
                                  if verdict else None)
        return st.grid, self._selected()

    def _plot(self):
        """A new plot of the drawn shape, showing what :meth:`_shown` says."""
        self._sent = shown, selected = self._shown()  # what the plot shows
        if self._drawn_shape[2] == "calendar":
            self._grid_plot = plots.CalendarPlot(shown, selected=selected)
        else:  # as high as the plan's days, also before there is a grid
            height = min(140 + 3 * 24 * self._drawn_shape[0], 720)
            self._grid_plot = plots.WindowGridPlot(self._columns(shown), selected=selected,
                                                   height=height,
                                                   zone=site_zone(self.state.scenario))
        self._grid_plot.on_tap(self._on_tap)
        return self._grid_plot.figure

    def _columns(self, grid):
        return None if grid is None else windows.departure_columns(grid, self._hours())

    @held
    def _on_change(self, *events):
        grid = self.state.grid
        columns = self._columns(grid)
        shape = self._shape(columns)
        if shape != self._drawn_shape or self._drawn_grid != (grid is not None):
            # size and axes are fixed when first drawn; the first results (or none any more)
            # get a new plot too, drawn as a page opened with results is
            self._drawn_shape, self._drawn_grid = shape, grid is not None
            self._legend.object = self._legend_text()
            self._pane.object = self._plot()
            return
        shown = self._shown()
        if self._sent[0] is shown[0] and self._sent[1] == shown[1]:
            return  # a new verdict of the same cell on the same grid (a trip input changed)
        self._sent = shown
        if self._drawn_shape[2] == "calendar":
            self._grid_plot.update(shown[0], selected=shown[1])
        else:  # the grid's columns: shown[0] is the state's grid
            self._grid_plot.update(columns, selected=shown[1])

    def _summary(self, evaluated, grid):
        return self.state.summary()

    def _on_tap(self, x=None, y=None):
        if x is None or y is None:
            return
        st = self.state
        if self._drawn_shape[2] == "calendar":
            departure = plots.calendar_departure(st.evaluated, x, y)
            if departure is not None:
                st.select_departure(departure)
            return
        cell = plots.grid_cell(self._columns(st.grid), x, y)
        if cell is not None:
            st.select_cell(*cell)

    def __panel__(self):
        return self._layout


# --------------------------------------------------------------------------------------------
# Trip (Figures 8–9)
# --------------------------------------------------------------------------------------------
class TripView(pn.viewable.Viewer):
    """The selected trip's time series on one time axis, phases shaded, limits drawn, first
    failure marked, and with speed adaptation the speeds sailed; the pointer's time moves the
    vessel on the map."""

    def __init__(self, state: PlanState, **params):
        super().__init__(**params)
        self.state = state
        st = state
        self._plot = FigurePane(self._new_plot(), css="owm-trip-plot")
        st.param.watch(self._on_trip, ["trip"])
        st.param.watch(self._on_verdict, ["verdict"])
        title = pn.pane.Markdown(pn.bind(self._title, st.param.verdict),
                                 css_classes=["owm-trip-title"], sizing_mode="stretch_width")
        speeds = pn.pane.Markdown(pn.bind(self._speed_note, st.param.trip),
                                  css_classes=["owm-trip-speed-note"],
                                  sizing_mode="stretch_width")
        self._layout = pn.Column(title, self._plot, speeds, css_classes=["owm-trip"],
                                 sizing_mode="stretch_width")

    def _new_plot(self):
        st = self.state
        self._trip_plot = plots.TripPlot(st.trip, st.verdict)
        self._trip_plot.on_pointer(self._on_pointer)
        self._shown = st.trip
        return self._trip_plot.figure

    @held
    def _on_trip(self, *events):
        st = self.state
        if plots.trip_panel_count(st.trip) != len(self._trip_plot.panels):
            self._plot.object = self._new_plot()  # adaptation on or off: a panel more or less
            return
        self._shown = st.trip
        self._trip_plot.update(st.trip, st.verdict)

    @held
    def _on_verdict(self, *events):
        st = self.state
        if self._shown is st.trip:  # a new trip draws its verdict with it
            self._trip_plot.update_marks(st.trip, st.verdict)

    @staticmethod
    def _speed_note(trip):
        if trip is None or plots.trip_is_adapted(trip):
            return ""
        return ("*Speed through the water*: shown with speed adaptation on (the Speed "
                "adaptation card); without it the vessel sails the route's planned leg speeds.")

    @staticmethod
    def _title(verdict):
        if not verdict:
            return "### Trip\nNo results yet."
        return (f"### {trip_title(verdict['departure'], verdict, verdict.get('time_zone'))}\n"
                "Sail-out (cyan), operation at the turbine (yellow), sail-in (pink); limits "
                "dashed red; the first failure a dotted red line.")

    def _on_pointer(self, time):
        self.state.cursor_time = time

    def __panel__(self):
        return self._layout


class WhyView(pn.viewable.Viewer):
    """Why the selected trip is feasible, not feasible or unknown, in plain words."""

    def __init__(self, state: PlanState, **params):
        super().__init__(**params)
        self.state = state
        self._pane = pn.pane.Markdown(pn.bind(self._text, state.param.verdict),
                              css_classes=["owm-why"], sizing_mode="stretch_width")

    @staticmethod
    def _text(verdict):
        why = verdict.get("why", "Run the plan to see why a trip is feasible or not.")
        return "**Why:** " + html.escape(why)

    def __panel__(self):
        return self._pane


# --------------------------------------------------------------------------------------------
# Comparison (Figures 11–12)
# --------------------------------------------------------------------------------------------
class ComparisonView(pn.viewable.Viewer):
    """Motion planner vs Hs thresholds: shares per limit pair (Figure 11), the calibrated Hs
    pair of the current limits, monthly success rates (Figure 12) and, for an ensemble, the
    probability of success per departure."""

    calibration = param.Parameter(default=None, doc="The 81-pair calibration shown")

    def __init__(self, state: PlanState, **params):
        super().__init__(**params)
        self.state = state
        st = state
        self._bars = plots.ComparisonBars()
        self._monthly = plots.MonthlyBars()
        self._probability = plots.ProbabilityPlot()
        state.param.watch(self._on_comparison, ["comparison"])
        self.param.watch(self._on_calibration, ["calibration"])
        self._layout = pn.Column(
            pn.pane.Markdown(pn.bind(self._text, st.param.comparison),
                     css_classes=["owm-calibration"], sizing_mode="stretch_width"),
            FigurePane(self._bars.figure, css="owm-figure11"),
            FigurePane(self._monthly.figure, css="owm-figure12"),
            # always drawn, empty without members (the note says why)
            FigurePane(self._probability.figure, css="owm-probability"),
            pn.pane.Markdown(pn.bind(self._probability_note, st.param.comparison),
                             css_classes=["owm-probability-note"], sizing_mode="stretch_width"),
            css_classes=["owm-comparison"], sizing_mode="stretch_width")
        self._on_comparison()

    def _on_comparison(self, *events):
        comparison = self.state.comparison
        with pn.io.hold():  # one message to the browser for the three figures
            calibration = comparison.get("calibration")
            if calibration is not self.calibration:  # the 81 pairs change only with a run
                self.calibration = calibration  # redraws Figure 11 (_on_calibration)
            self._monthly.update(comparison.get("monthly"))
            self._probability.update(comparison.get("probability"))

    def _on_calibration(self, event):
        self._bars.update(event.new)

    @staticmethod
    def _probability_note(comparison):
        if comparison.get("probability") is not None:
            return ""
        return ("**Probability of success per departure**: does not apply, the data have no "
                "ensemble members (set *Ensemble members* in the Data card, or open an "
                "ensemble forecast).")

    def _text(self, comparison):
        cur = comparison.get("current")
        if cur is None:
            return "### Comparison with Hs thresholds\nNo trip with known states yet."
        msi, bow = float(cur["msi_limit"]), float(cur["bow_heave_limit"])
        share = {k: 100 * float(cur[k]) for k in ("true_positive", "true_negative",
                                                  "false_positive", "false_negative")}
        return (
            "### Comparison with Hs thresholds\n"
            f"For MSI ≤ {msi:g} % and bow heave ≤ {bow:.2f} m the Hs planner with the same "
            f"success rate is **Hs sail-out ≤ {float(cur['hs_sail_out_limit']):.2f} m, Hs at the "
            f"site ≤ {float(cur['hs_site_limit']):.2f} m** (success rates "
            f"{100 * float(cur['success_rate_motion']):.0f} % vs "
            f"{100 * float(cur['success_rate_hs']):.0f} % of {int(cur.attrs['n_known'])} known "
            f"trips). They agree on {share['true_positive']:.0f} % go and "
            f"{share['true_negative']:.0f} % no-go; Hs says go where motions say no on "
            f"{share['false_positive']:.0f} % (a wasted trip) and no where motions say go on "
            f"{share['false_negative']:.0f} % (a lost day).")

    def __panel__(self):
        return self._layout


# --------------------------------------------------------------------------------------------
# Controls and export
# --------------------------------------------------------------------------------------------
class Controls(pn.viewable.Viewer):
    """Grouped, parameter-driven controls of the plan, with units and bounds."""

    def __init__(self, state: PlanState, *, new_plan=None, **params):
        super().__init__(**params)
        self.state = state
        st, sc = state, state.scenario
        w = pn.widgets

        upload = w.FileInput(accept=".toml", multiple=False, css_classes=["owm-upload"],
                             description=f"A scenario TOML file (≤ {MAX_UPLOAD_BYTES // 1024} "
                                         "kB); its relative paths resolve in the data folder")
        upload.param.watch(self._on_upload, ["value"])
        self._upload = upload
        data = pn.Card(
            w.Select.from_param(st.param.scenario_file, css_classes=["owm-scenario"]),
            pn.pane.Markdown("Or open a scenario file:", margin=(0, 10)), upload,
            w.MultiSelect.from_param(st.param.metocean_files, size=3),
            w.Select.from_param(st.param.bathymetry_file),
            # a constant depth instead of a bathymetry file (data.depth); a file replaces it
            w.FloatInput.from_param(sc.param.depth, name="Constant depth [m] (no bathymetry "
                                    "file)", step=1.0, css_classes=["owm-depth"]),
            w.Select.from_param(st.param.vessel_file),
            w.IntInput.from_param(sc.param.ensemble_members, name="Ensemble members "
                                  "(synthetic; 0 = deterministic)"),
            pn.pane.Markdown(pn.bind(lambda *_: f"The last run assumed: {st.assumed()}."
                                     if st.assumed() else "", st.param.evaluated),
                             css_classes=["owm-assumed"], sizing_mode="stretch_width"),
            *([] if new_plan is None else [NewPlanView(new_plan)]),
            title="Data", collapsed=False)

        self._table = w.Tabulator(st.route_table(), show_index=False, layout="fit_columns",
                                  widths={"lon": 90, "lat": 90},  # the speed's header whole
                                  configuration={"columnDefaults": {"headerWordWrap": True}},
                                  titles={"lon": "Lon [°E]", "lat": "Lat [°N]",
                                          "speed_kn": "Leg speed [kn]"},
                                  editors={"lon": {"type": "number", "step": 0.001},
                                           "lat": {"type": "number", "step": 0.001},
                                           "speed_kn": {"type": "number", "min": 0.5,
                                                        "max": 40, "step": 0.5}},
                                  css_classes=["owm-route-table"], sizing_mode="stretch_width")
        self._table.param.watch(self._on_table, ["value"])
        sc.param.watch(self._on_route, ["route_out"])
        route = pn.Card(
            pn.pane.Markdown("Waypoints Port → Site; the speed is that of the leg starting at "
                     "the point. Edit here or drag the points on the map.",
                     margin=(0, 10)),
            self._table,
            _refusal_note(st, "route"),
            w.FloatInput.from_param(sc.param.back_speed_kn, name="Speed back on the same track "
                                    "[kn]", step=0.5),
            title="Route and speeds")

        schedule = pn.Card(
            w.DatePicker.from_param(sc.param.start, name="First day [UTC]"),
            w.DatePicker.from_param(sc.param.end, name="Last day [UTC]"),
            self._hours_widget(),
            w.FloatInput.from_param(sc.param.operation_hours, name="Work at the turbine [h]",
                                    step=0.5, css_classes=["owm-operation-hours"]),
            w.FloatInput.from_param(sc.param.max_time_at_sea_hours,
                                    name="Longest time at sea [h]", step=0.5),
            _refusal_note(st, "schedule"),
            w.FloatInput.from_param(sc.param.time_step_s, name="Time step [s]", step=30),
            title="Schedule")

        ladder = pn.Card(
            w.FloatInput.from_param(st.param.landing, css_classes=["owm-landing"]),
            w.FloatInput.from_param(sc.param.rung_spacing, name="Rung spacing [m]", step=0.01,
                                    css_classes=["owm-rung-spacing"]),
            w.IntInput.from_param(sc.param.rungs, name="Rungs the bow may cover",
                                  css_classes=["owm-rungs"]),
            pn.pane.Markdown(pn.bind(lambda *_: f"**{st.bow_heave_limit_text()}**",
                                     sc.param.rungs, sc.param.rung_spacing),
                     css_classes=["owm-bow-limit"]),
            # what the limit is compared with (docs/physics.md, "Which bow heave"): a re-run
            w.Select.from_param(sc.param.bow_statistic, name="Bow heave judged as",
                                css_classes=["owm-bow-statistic"]),
            title="Boat landing and ladder")

        comfort = pn.Card(
            w.FloatInput.from_param(sc.param.msi_sail_out_limit, name="MSI limit sail-out [%]",
                                    step=1, css_classes=["owm-msi-out"]),
            w.FloatInput.from_param(sc.param.msi_sail_in_limit, name="MSI limit sail-in [%]",
                                    step=1, css_classes=["owm-msi-in"]),
            w.Checkbox.from_param(sc.param.require_sail_in, name="The sail-in limit counts"),
            w.Select.from_param(sc.param.msi_measure, name="MSI acceleration measure"),
            pn.pane.Markdown(_MSI_NOTE, styles={"font-size": "0.85em"}),
            w.Select.from_param(sc.param.msi_point, name="MSI evaluated at"),
            title="Seasickness (MSI)")

        engine = pn.Card(
            w.Select.from_param(sc.param.engine, name="Response engine"),
            w.FloatInput.from_param(sc.param.gamma, name="JONSWAP γ", step=0.1),
            title="Engine", collapsed=True)

        self._button = w.Button(name="Run", button_type="primary", disabled=st.param.running,
                                css_classes=["owm-run"])
        self._button.on_click(self._on_run)
        run = pn.Column(
            pn.Row(self._button, w.Checkbox.from_param(st.param.auto_run)),
            w.Progress(value=st.param.progress, max=100, active=st.param.running,
                       sizing_mode="stretch_width", css_classes=["owm-progress"]),
            pn.pane.Markdown(pn.bind(self._status, st.param.status, st.param.stale,
                                     st.param.running), css_classes=["owm-status"]),
            pn.pane.Alert(st.param.error, alert_type="danger", css_classes=["owm-error"],
                          visible=pn.bind(bool, st.param.error), sizing_mode="stretch_width"),
            sizing_mode="stretch_width")
        for card in (data, route, schedule, ladder, comfort, engine):
            card.sizing_mode = "stretch_width"  # every card the sidebar's width
        # the limits a planner changes most first, the files last
        self._layout = pn.Column(run, comfort, ladder, schedule, route, data, engine,
                                 sizing_mode="stretch_width")

    def _hours_widget(self):
        sc = self.state.scenario
        widget = pn.widgets.MultiChoice(name="Departure hours [h UTC]",
                                        options=list(range(24)),
                                        value=sorted(int(h) for h in sc.departure_hours),
                                        css_classes=["owm-departures"])

        def push(event):
            hours = sorted(int(h) for h in event.new)
            if hours and hours != sorted(int(h) for h in sc.departure_hours):
                sc.departure_hours = hours

        def pull(*events):
            value = sorted(int(h) for h in sc.departure_hours)
            if value != widget.value:
                widget.value = value

        widget.param.watch(push, ["value"])
        sc.param.watch(pull, ["departure_hours"])
        return widget

    @staticmethod
    def _status(status, stale, running):
        if running:
            return f"⏳ {status}"
        note = " — **inputs changed: press Run**" if stale else ""
        return f"{status}{note}"

    async def _on_run(self, event):
        await self.state.run()

    def _on_upload(self, event):
        if event.new is not None:
            self.state.load_upload(self._upload.filename, event.new)

    def _on_table(self, event):
        frame = event.new
        if frame is None or frame.empty:
            return
        if not self.state.set_route(frame[["lon", "lat", "speed_kn"]].to_numpy().tolist()):
            self._table.value = self.state.route_table()  # refused: the planned route again

    def _on_route(self, *events):
        frame = self.state.route_table()
        if not frame.equals(self._table.value.reset_index(drop=True)):
            self._table.value = frame

    def __panel__(self):
        return self._layout


def _refusal_note(state: PlanState, where: str) -> pn.pane.Alert:
    """The plan's refusal of a change, in the planner's words, shown next to the widgets of
    ``where`` ("schedule", "route") that caused it."""
    def text(refusal):
        return f"Not planned: {refusal['text']}." if refusal.get("where") == where else ""

    return pn.pane.Alert(pn.bind(text, state.param.refusal), alert_type="warning",
                         visible=pn.bind(lambda r: r.get("where") == where, state.param.refusal),
                         css_classes=[f"owm-{where}-refusal"], sizing_mode="stretch_width")


class StaleNotice(pn.viewable.Viewer):
    """Over the results: whether they are those of the plan in the sidebar, and if a change
    was refused, why, in the planner's words."""

    def __init__(self, state: PlanState, **params):
        super().__init__(**params)
        self.state = state
        args = (state.param.stale, state.param.refusal, state.param.running,
                state.param.evaluated)
        self._pane = pn.pane.Alert(pn.bind(self._text, *args), alert_type="warning",
                                   visible=pn.bind(self._shown, *args),
                                   css_classes=["owm-stale"], sizing_mode="stretch_width")

    @staticmethod
    def _shown(stale, refusal, running, evaluated):
        return evaluated is not None and (bool(refusal) or (stale and not running))

    @staticmethod
    def _text(stale, refusal, running, evaluated):
        if refusal:
            return ("**The results below are those of the previous plan**: the change was not "
                    f"planned, {html.escape(refusal['text'])}.")
        return "**The results below are those of the previous plan**: the plan changed, press Run."

    def __panel__(self):
        return self._pane


#: In the click: a tab for the report (named, so that the report knows to print itself).
_OPEN_REPORT_JS = """
const tab = window.open('', 'owm-report');
if (tab) {
  tab.document.title = 'owm_panel report';
  tab.document.body.textContent = 'Preparing the report…';
}
window.owmReportTab = tab;
"""
#: When the report arrives: written into the tab opened by the click.
_WRITE_REPORT_JS = """
const text = cb_obj.value, tab = window.owmReportTab;
if (!text || !tab || tab.closed) { return; }
tab.document.open(); tab.document.write(text); tab.document.close();
window.owmReportTab = null;
cb_obj.value = '';  // written: neither the page nor the server keeps the report
"""


class ExportView(pn.viewable.Viewer):
    """Downloads: departures table (CSV), window grid (CSV), results (NetCDF), HTML report."""

    def __init__(self, state: PlanState, **params):
        super().__init__(**params)
        self.state = state
        name = pn.bind(lambda *_: _slug(state.scenario.title), state.param.evaluated)

        def button(label, fn, suffix, css):
            return pn.widgets.FileDownload(
                callback=self._guard(fn), filename=pn.bind(lambda n: f"{n}{suffix}", name),
                label=label, button_type="default", css_classes=[css],
                sizing_mode="stretch_width")

        self._layout = pn.Card(
            button("Departures table (CSV)", state.windows_csv, "_windows.csv", "owm-csv"),
            button("Window grid (CSV)", state.grid_csv, "_grid.csv", "owm-grid-csv"),
            button("Results (NetCDF)", state.results_netcdf, "_results.nc", "owm-netcdf"),
            button("One-page report (HTML)", lambda: build_report(state).encode("utf-8"),
                   "_report.html", "owm-report"),
            *self._print_button(),
            title="Export", sizing_mode="stretch_width")

    def _print_button(self):
        """"Print / PDF": the report in a new tab, which opens the browser's print dialog
        once its plots are drawn. The tab is opened in the click itself (a tab opened later,
        when the report arrives, would be a pop-up the browser blocks); the report then
        reaches it through a hidden text box."""
        self._report_text = pn.widgets.TextAreaInput(value="", max_length=2**31 - 1,
                                                     visible=False,
                                                     css_classes=["owm-print-report"])
        self._report_text.jscallback(value=_WRITE_REPORT_JS)
        press = pn.widgets.Button(name="Print / PDF", button_type="default",
                                  css_classes=["owm-print"], sizing_mode="stretch_width")
        press.js_on_click(code=_OPEN_REPORT_JS)
        press.on_click(self._on_print)
        return press, self._report_text

    def _on_print(self, event):
        try:
            text = build_report(self.state)
        except OwmError as exc:
            self.state.error = str(exc)
            text = f"<p>No report: {html.escape(str(exc))}.</p>"
        self._report_text.value = ""  # the same report again is still a change
        self._report_text.value = text

    def _guard(self, fn):
        def callback():
            try:
                return io.BytesIO(fn())
            except OwmError as exc:
                self.state.error = str(exc)
                return io.BytesIO(b"")

        return callback

    def __panel__(self):
        return self._layout
