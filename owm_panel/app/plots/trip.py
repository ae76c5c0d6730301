"""The selected trip's time series (the seed's Figures 8–9): bow heave, MSI, Hs (sea, swell,
total), swell Tp, directions, and with speed adaptation the speeds sailed, the phases shaded,
limits and the first failure marked, on one time axis."""

from __future__ import annotations

import numpy as np
from bokeh import events
from bokeh.layouts import gridplot
from bokeh.models import ColumnDataSource, HoverTool, Range1d

from ...constants import KNOT
from ...nomenclature import label
from .figure import columns, new_figure

__all__ = ["PHASE_COLOURS", "TRIP_PANEL_HEIGHT", "TripPlot", "phase_span_columns",
           "trip_curve_columns", "trip_is_adapted", "trip_limit_columns", "trip_mark_values",
           "trip_panel_count", "trip_plot"]

#: Phase shading of the trip plot (the seed's Figures 8–9): sail-out, operation, sail-in.
PHASE_COLOURS = {0: "#7fdbff", 1: "#ffe066", 2: "#ff9ecf"}
_PHASE_NAMES = {0: "sail-out", 1: "operation", 2: "sail-in"}
#: What a trip panel shows of a trip: these always, the speeds [kn] only for a trip sailed
#: with speed adaptation (:func:`trip_is_adapted`).
_TRIP_VALUES = ("bow_heave", "msi", "hs", "hs_sea", "hs_swell", "tp_swell", "dir_swell",
                "course")
_TRIP_SPEEDS = ("speed_through_water", "speed_over_ground", "planned_speed")
#: Per panel: its title, y label, and per curve the trip variable, its colour and its label
#: in the panel's legend (None: a panel of one curve, no legend). The last panel (speeds)
#: only for an adapted trip.
_PANELS = (
    ("Bow heave at the transfer point", label("bow_heave"),
     (("bow_heave", "#1f77b4", None),)),
    ("Motion sickness incidence (2 h)", label("msi"), (("msi", "#6a3d9a", None),)),
    ("Significant wave height (sea and swell)", "Hs [m]",
     (("hs", "#000000", "total"), ("hs_sea", "#2ca02c", "sea"),
      ("hs_swell", "#ff7f0e", "swell"))),
    ("Swell peak period", label("tp_swell"), (("tp_swell", "#ff7f0e", None),)),
    ("Swell direction and vessel course", "Direction [°]",
     (("dir_swell", "#ff7f0e", "swell from"), ("course", "#1f77b4", "vessel course"))),
    ("Speed through the water (speed adaptation)", "Speed [kn]",
     (("speed_through_water", "#1f77b4", "through the water"),
      ("speed_over_ground", "#ff7f0e", "over ground"),
      ("planned_speed", "#7f7f7f", "planned (leg)"))),
)
#: Height of a trip panel [px], and what the bottom panel adds for the time axis.
TRIP_PANEL_HEIGHT, _TIME_AXIS_HEIGHT = 160, 50
_LIMIT_COLOUR = "#d50000"


def trip_is_adapted(trip) -> bool:
    """Whether the trip was sailed with speed adaptation: only then do its results hold the
    legs' ``planned_speed`` beside the speed the skipper chose (:mod:`owm_panel.trips.adaptive`).
    """
    return trip is not None and "planned_speed" in trip.variables


def trip_panel_count(trip) -> int:
    """Panels of :class:`TripPlot` for ``trip``: five, six with speed adaptation."""
    return len(_PANELS) if trip_is_adapted(trip) else len(_PANELS) - 1


def _trip_steps(trip):
    """Times and phases of the steps at sea (padding dropped), and their values (speeds in
    kn)."""
    if trip is None:
        return (np.array([], "datetime64[ns]"), np.array([], np.int8),
                {k: np.array([]) for k in _TRIP_VALUES + _TRIP_SPEEDS})
    # through ``variables``: ``trip[k]`` builds a DataArray with its coordinates per column
    var = trip.variables
    keep = var["phase"].values >= 0
    values = {k: var[k].values[keep].astype(float) for k in _TRIP_VALUES}
    if trip_is_adapted(trip):
        values.update({k: var[k].values[keep].astype(float) / KNOT for k in _TRIP_SPEEDS})
    return var["time"].values[keep], var["phase"].values[keep], values


def trip_curve_columns(trip) -> dict:
    """The columns every panel's curves draw: ``time`` and the trip's values at sea
    (``bow_heave`` [m], ``msi`` [%], ``hs``, ``hs_sea``, ``hs_swell`` [m], ``tp_swell`` [s],
    ``dir_swell``, ``course`` [° coming from, nautical], with speed adaptation the speeds
    [kn])."""
    t, _, values = _trip_steps(trip)
    return columns({"time": t, **values})


def phase_span_columns(trip) -> dict:
    """The sail-out, operation and sail-in of a trip as time spans: per phase present, its
    first and last step (``time``, ``time_end``), its name and its ``colour``."""
    t, phase, _ = _trip_steps(trip)
    codes = [c for c in PHASE_COLOURS if (phase == c).any()]
    return columns({
        "time": np.array([t[np.argmax(phase == c)] for c in codes], "datetime64[ns]"),
        "time_end": np.array([t[phase.size - 1 - np.argmax(phase[::-1] == c)] for c in codes],
                             "datetime64[ns]"),
        "phase": np.array([_PHASE_NAMES[c] for c in codes], object),
        "colour": np.array([PHASE_COLOURS[c] for c in codes], object)})


def trip_mark_values(verdict) -> list[tuple]:
    """What the bow-heave and MSI panels draw of a verdict: per panel its limits, and the
    first failure's time if the failure is that panel's (else None).

    Parameters
    ----------
    verdict : dict or None
        ``limits`` (MSI out [%], bow heave [m], MSI in [%]), ``failure`` and ``failure_time``
        (see :class:`owm_panel.app.state.PlanState`); empty or None: no marks.
    """
    verdict = verdict or {}
    limits = verdict.get("limits", (np.nan,) * 3)
    failure = verdict.get("failure", "")
    return [((limits[1],), verdict["failure_time"] if failure.startswith("operation") else None),
            ((limits[0], limits[2]),
             verdict["failure_time"] if failure.startswith("sail-") else None)]


def trip_limit_columns(trip, verdict) -> list[tuple[dict, dict]]:
    """Per panel with limits (bow heave, MSI): its limit lines, dashed over the phases they
    apply to (NaN-separated, the panel's own quantity as the column), and its first failure's
    ``time`` (none when the failure is another panel's)."""
    t, phase, _ = _trip_steps(trip)
    marks = trip_mark_values(verdict if trip is not None else None)
    out = []
    for (limits, failure), name, codes in zip(marks, ("bow_heave", "msi"), ((1,), (0, 2)),
                                              strict=True):
        xs, ys = [], []
        for code, value in zip(codes, limits, strict=True):
            inside = np.nonzero(phase == code)[0]
            if inside.size and np.isfinite(value):
                xs += [t[inside[0]], t[inside[-1]], np.datetime64("NaT")]
                ys += [value, value, np.nan]
        out.append(({"time": np.array(xs, "datetime64[ns]"), name: np.array(ys, float)},
                    {"time": np.array([] if failure is None else [failure],
                                      "datetime64[ns]")}))
    return out


def _time_span(t) -> tuple:
    """The x range of a trip: its first and last step (an hour of 2000-01-01 without one)."""
    if t.size == 0:
        t = np.array(["2000-01-01T00:00", "2000-01-01T01:00"], "datetime64[ns]")
    return t[0], t[-1]


class TripPlot:
    """The trip's panels on one time axis (a ``gridplot``, one toolbar): the phases shaded,
    every curve from one source, and on the bow-heave and MSI panels the limits (dashed red)
    and the first failure (a dotted red line).

    Parameters
    ----------
    trip : xarray.Dataset or None
        One trip of a trips dataset (dims ``step``; ``time, phase, bow_heave, msi, hs,
        hs_sea, hs_swell, tp_swell, dir_swell, course``; adapted: also
        ``speed_through_water, speed_over_ground, planned_speed`` [m/s]).
    verdict : dict, optional
        Its verdict (:func:`trip_mark_values`).
    adapted : bool, optional
        With the speed panel (:func:`trip_panel_count`); by default as ``trip`` was sailed.

    Attributes
    ----------
    figure : bokeh.models.GridPlot
        The panels, top first; :attr:`panels` are its figures.
    """

    def __init__(self, trip=None, verdict=None, *, adapted=None):
        n = trip_panel_count(trip) if adapted is None else len(_PANELS) - (not adapted)
        self._speeds = n == len(_PANELS)
        curves = self._curve_columns(trip)
        # one axis: panning one panel moves them all
        self.x_range = Range1d(*_time_span(curves["time"]))
        self._curves = ColumnDataSource(data=curves)
        self._spans = ColumnDataSource(data=phase_span_columns(trip))
        marks = trip_limit_columns(trip, verdict)
        self._limits = [ColumnDataSource(data=limit) for limit, _ in marks]
        self._failures = [ColumnDataSource(data=failure) for _, failure in marks]
        self._drawn_marks = trip_mark_values(verdict if trip is not None else None)
        self.panels = [self._panel(i, time_axis=i == n - 1) for i in range(n)]
        self.figure = gridplot([[f] for f in self.panels], merge_tools=True,
                               toolbar_location="right", sizing_mode="stretch_width")

    def _panel(self, i, *, time_axis):
        title, ylabel, curves = _PANELS[i]
        fig = new_figure(title=title, y_axis_label=ylabel, x_axis_label="Time [UTC]",
                         x_axis_type="datetime", x_range=self.x_range,
                         y_range=Range1d(0, 360) if i == 4 else None,
                         height=TRIP_PANEL_HEIGHT + (_TIME_AXIS_HEIGHT if time_axis else 0))
        fig.xaxis.visible = time_axis  # the ticks and labels once, under the last panel
        fig.min_border_left = 75  # the frames line up whatever the tick labels' widths
        fig.vstrip(x0="time", x1="time_end", source=self._spans, fill_color="colour",
                   fill_alpha=0.35, line_alpha=0)
        drawn = []
        for key, colour, what in curves:
            legend = {"legend_label": what} if what else {}
            if i == 4:  # directions: points, a line would jump at 0/360°
                r = fig.scatter("time", key, source=self._curves, size=3, color=colour,
                                **legend)
            else:  # round joins: a miter join draws a spike where the line turns back
                r = fig.line("time", key, source=self._curves, line_width=2,
                             line_join="round", color=colour,
                             line_dash="dashed" if key == "planned_speed" else "solid",
                             **legend)
            drawn.append(r)
        if i < 2:  # bow heave and MSI: their limits and the first failure
            name = curves[0][0]
            fig.line("time", name, source=self._limits[i], line_width=2, line_join="round",
                     color=_LIMIT_COLOUR, line_dash="dashed")
            fig.vspan(x="time", source=self._failures[i], line_color=_LIMIT_COLOUR,
                      line_width=2, line_dash="dotted")
        fig.add_tools(HoverTool(renderers=drawn[:1], mode="vline", tooltips=[
            ("time", "@time{%a %d %b %H:%M} UTC"),
            *((what or ylabel, f"@{{{key}}}{{0.00}}") for key, _, what in curves)],
            formatters={"@time": "datetime"}))
        if fig.legend:  # at the right, outside the frame (laid out once, never again)
            legend = fig.legend[0]
            legend.location = "top_left"
            legend.label_text_font_size = "8pt"
            legend.spacing = 0
            legend.padding = 2
            fig.add_layout(legend, "right")
        return fig

    def on_pointer(self, callback) -> None:
        """Call ``callback(time)`` with the time [numpy.datetime64] under the pointer as it
        moves over any panel."""
        def moved(event):
            if event.x is not None:
                callback(np.datetime64(int(event.x), "ms").astype("datetime64[ns]"))
        for fig in self.panels:
            fig.on_event(events.MouseMove, moved)

    def _curve_columns(self, trip) -> dict:
        """:func:`trip_curve_columns`, the speeds only with their panel."""
        data = trip_curve_columns(trip)
        if not self._speeds:
            for k in _TRIP_SPEEDS:
                data.pop(k, None)
        return data

    def update(self, trip, verdict) -> None:
        """Draw another trip (of the same number of panels) and its verdict."""
        data = self._curve_columns(trip)
        self._curves.data = data
        self._spans.data = phase_span_columns(trip)
        start, end = _time_span(data["time"])
        self.x_range.update(start=start, end=end)
        self.update_marks(trip, verdict, force=True)

    def update_marks(self, trip, verdict, *, force=False) -> None:
        """Draw another verdict's limits and failure: only on the panels whose marks change
        (a new MSI limit redraws the MSI panel, not the bow-heave one)."""
        marks = trip_mark_values(verdict if trip is not None else None)
        columns_ = trip_limit_columns(trip, verdict)
        for i, (shown, drawn) in enumerate(zip(marks, self._drawn_marks, strict=True)):
            if force or repr(shown) != repr(drawn):  # repr: NaN limits compare equal
                self._limits[i].data, self._failures[i].data = columns_[i]
        self._drawn_marks = marks


def trip_plot(trip, verdict=None, *, title=None):
    """The panels of :class:`TripPlot` for one trip (a static figure: a report, a notebook),
    with an optional ``title`` over the first panel."""
    plot = TripPlot(trip, verdict)
    if title:
        plot.panels[0].title.text = title
    return plot.figure
