"""Pure builders: datasets in, HoloViews elements out (no state, no Panel, no I/O).

Each builder returns the same element type whatever its input (an empty element when there is
nothing to show), so that ``hv.DynamicMap`` callbacks built on them stay valid. Colours follow
the seed's figures [1]_: phases cyan (sail-out), yellow (operation), pink (sail-in) as in its
Figures 8–9; window cells green (within the limit) or red (above it), night shaded grey, as in
its Figure 10; grey true positives under the coloured disagreements (false positives and false
negatives) as in its Figure 11.

References
----------
.. [1] F. Tomaselli, M. Dixen, R. Bolaños Sanchez and O. Tornfeldt Sørensen, "Decision-making
   tool for offshore wind operation and maintenance based on vessel motions," Frontiers in
   Marine Science, vol. 7, 588624, 2021. :doi:`10.3389/fmars.2020.588624`
"""

from __future__ import annotations

import functools

import holoviews as hv
import holoviews.plotting.bokeh  # registers the backend that .opts() needs
import numpy as np
import pandas as pd
from bokeh.models import HoverTool

from ...constants import KNOT
from ...local_time import local_clocks
from ...nomenclature import label

__all__ = [
    "CALENDAR_COLOURS",
    "GRID_COLOURS",
    "LEG_SPEED_RANGE",
    "MARKER_COLOURS",
    "PHASE_COLOURS",
    "TRIP_PANEL_HEIGHT",
    "alternative_routes",
    "bathymetry_mesh",
    "calendar_departure",
    "comparison_bars",
    "failure_marker",
    "grid_cell",
    "land",
    "leg_colours",
    "monthly_bars",
    "phase_spans",
    "place_markers",
    "probability_plot",
    "route_legs",
    "trip_bodies",
    "trip_is_adapted",
    "trip_layers",
    "trip_mark_values",
    "trip_marks",
    "trip_panel_count",
    "trip_panel_options",
    "trip_panels",
    "trip_pointer_layer",
    "trip_track",
    "validation_scatter",
    "vessel_marker",
    "waypoints",
    "window_calendar",
    "window_cells",
    "window_grid_plot",
    "window_titles",
]

#: Phase shading of the trip plot (the seed's Figures 8–9): sail-out, operation, sail-in.
PHASE_COLOURS = {0: "#7fdbff", 1: "#ffe066", 2: "#ff9ecf"}
#: Window-grid cells: within the limit, above it, no data (darker at night).
GRID_COLOURS = {"ok": "#2ca25f", "exceeded": "#de2d26", "no data": "#bdbdbd"}
#: Map markers: the vessel at the cursor time and the selected trip's first failure.
MARKER_COLOURS = {"vessel": "#00c853", "first failure": "#d50000"}
_PHASE_NAMES = {0: "sail-out", 1: "operation", 2: "sail-in"}
_LON, _LAT = hv.Dimension("lon", label="Longitude [°E]"), hv.Dimension("lat",
                                                                       label="Latitude [°N]")
_TIME = hv.Dimension("time", label="Time [UTC]")


#: One hover tool for the whole map: every layer that answers a hover names itself in words in
#: its ``info`` column ("Leg 2: 21 kn", "Depth 14 m", "Port"), and HoloViews merges the hover
#: tools of an overlay's layers that have the same tooltips into one.
#: Each layer names one item (the nearest) under the pointer: a track's steps a minute apart,
#: out and back on one route, would stack a dozen lines.
_MAP_HOVER = {"tools": [HoverTool(tooltips=[("", "@info")], limit=1)]}
_MAP_OPTS = {**_MAP_HOVER, "show_legend": False}
#: Leg colours by speed over ground, 0–30 kn (Bokeh's Plasma palette, as the legend under the
#: map draws them).
LEG_SPEED_RANGE = (0.0, 30.0)
_GRID_BLOCKS = {
    "bow_heave_site": ("Bow heave at the site", "bow_heave_limit", "m", 2),
    "msi_max_out": ("Max MSI Port → Site", "msi_sail_out_limit", "%", 0),
    "msi_max_in": ("Max MSI Site → Port", "msi_sail_in_limit", "%", 0),
}


# --------------------------------------------------------------------------------------------
# Map
# --------------------------------------------------------------------------------------------
def bathymetry_mesh(bathymetry) -> hv.QuadMesh:
    """Still-water depth [m] on the bathymetry's rectilinear grid (land transparent), with its
    colour bar under the map and the depth in words for the map's hover ("Depth 14 m").

    Parameters
    ----------
    bathymetry : xarray.Dataset
        ``elevation`` [m] (negative below sea level) on ascending ``latitude``, ``longitude``.
    """
    lon = bathymetry["longitude"].values
    lat = bathymetry["latitude"].values
    depth = -bathymetry["elevation"].values.astype(float)
    depth = np.where(depth > 0, depth, np.nan)  # land (depth ≤ 0) is drawn by land()
    words = np.where(np.isnan(depth), "Land",
                     np.char.add(np.char.add("Depth ", np.char.mod(
                         "%.0f", np.nan_to_num(depth))), " m"))
    return hv.QuadMesh((lon, lat, depth, words), kdims=[_LON, _LAT],
                       vdims=[hv.Dimension("depth", label="Depth [m]"), "info"]).opts(
        cmap="Blues", clim=(0.0, 30.0), line_alpha=0, colorbar=True,
        colorbar_position="bottom", clabel="Depth [m]", **_MAP_HOVER)
    # the bar below the map: an overlay draws one colour bar per side (the track's MSI at the
    # right)


def land(polygons) -> hv.Polygons:
    """Land polygons ``[[outer, *holes], …]`` of (n, 2) arrays (lon, lat) [°E, °N]."""
    data = [{"lon": rings[0][:, 0], "lat": rings[0][:, 1],
             "holes": [[np.asarray(h) for h in rings[1:]]]} for rings in polygons]
    return hv.Polygons(data, kdims=[_LON, _LAT]).opts(
        color="#e8dcc0", line_color="#9c8b62", line_width=0.7)


def _points(points) -> np.ndarray:
    return np.asarray(points, dtype=float).reshape(-1, 3)


def leg_colours(speeds) -> list[str]:
    """The colour of a leg of each speed [kn] on the map (Plasma over :data:`LEG_SPEED_RANGE`)."""
    from bokeh.palettes import Plasma256

    lo, hi = LEG_SPEED_RANGE
    index = np.clip((np.asarray(speeds, float) - lo) / (hi - lo) * 256, 0, 255).astype(int)
    return [Plasma256[i] for i in np.atleast_1d(index)]


def route_legs(points, *, back=None) -> hv.Segments:
    """The route's legs coloured by their speed over ground [kn] (:func:`leg_colours`), each
    named for the map's hover ("Leg 2: 21 kn", "Way back, leg 1: 20 kn"; legs counted from 1).

    Parameters
    ----------
    points : sequence of [lon °E, lat °N, speed kn]
        Waypoints Port → Site; the speed is that of the leg starting at the point.
    back : sequence of [lon, lat, speed], optional
        A separate way back, coloured by its own speeds.
    """
    rows = []
    for pts, way in ((_points(points), "out"), (_points(back or []), "back")):
        for i in range(len(pts) - 1):
            name = f"Leg {i + 1}" if way == "out" else f"Way back, leg {i + 1}"
            rows.append((pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1], pts[i, 2], way,
                         i, f"{name}: {pts[i, 2]:g} kn"))
    frame = pd.DataFrame(rows, columns=["lon", "lat", "lon1", "lat1", "speed_kn", "way", "leg",
                                        "info"])
    frame["colour"] = leg_colours(frame["speed_kn"].values) if len(frame) else []
    return hv.Segments(frame, kdims=[_LON, _LAT, "lon1", "lat1"],
                       vdims=[hv.Dimension("speed_kn", label="Leg speed [kn]"), "way",
                              "leg", "info", "colour"]).opts(
        color="colour", line_width=9, alpha=0.7, **_MAP_OPTS)


def waypoints(points) -> hv.Points:
    """The route's waypoints (drag them to edit the route)."""
    pts = _points(points)
    frame = pd.DataFrame({"lon": pts[:, 0], "lat": pts[:, 1], "speed_kn": pts[:, 2]})
    return hv.Points(frame, kdims=[_LON, _LAT],
                     vdims=[hv.Dimension("speed_kn", label="Leg speed [kn]")]).opts(
        size=11, color="white", line_color="black", line_width=1.5, show_legend=False)
    # no hover: the legs under the points name their speeds


def new_plan_markers(rows) -> hv.Points:
    """Rings at the new plan's port and site: ``rows`` of (lon [°E], lat [°N], place), place
    "new port" or "new site"; named in the map's one hover tool."""
    frame = pd.DataFrame(list(rows), columns=["lon", "lat", "place"])
    frame["info"] = np.array([f"New plan's {p.split()[-1]}" for p in frame["place"]], dtype=str)
    return hv.Points(frame, kdims=[_LON, _LAT], vdims=["place", "info"]).opts(
        marker="circle", size=16, fill_alpha=0.0, line_width=3, color="place",
        cmap={"new port": "#444444", "new site": "#ff7f0e"}, **_MAP_OPTS)


def place_markers(points) -> hv.Points:
    """Port (first waypoint) and turbine (last waypoint) markers."""
    pts = _points(points)
    if len(pts) == 0:
        frame = pd.DataFrame({"lon": [], "lat": [], "place": [], "info": []})
    else:
        frame = pd.DataFrame({"lon": [pts[0, 0], pts[-1, 0]], "lat": [pts[0, 1], pts[-1, 1]],
                              "place": ["port", "turbine"], "info": ["Port", "Turbine"]})
    return hv.Points(frame, kdims=[_LON, _LAT], vdims=["place", "info"]).opts(
        marker="square", size=14, color="place", cmap={"port": "#444444",
                                                       "turbine": "#ff7f0e"},
        **_MAP_OPTS)


def trip_track(trip) -> hv.Segments:
    """The selected trip's track: each transit step from (``lon``, ``lat``) to (``lon1``,
    ``lat1``), coloured by its MSI [%] (its colour bar at the right of the map), named for the
    map's hover ("Sail-out: MSI 23 %")."""
    if trip is None:
        steps = {c: np.array([], float) for c in ("lon", "lat", "lon1", "lat1", "msi")}
        steps["info"] = np.array([], object)
    else:
        keep = trip["phase"].values >= 0
        lon, lat = trip["lon"].values[keep], trip["lat"].values[keep]
        msi = trip["msi"].values[keep].astype(float)
        phase = trip["phase"].values[keep]
        moving = phase != 1
        ok = moving[:-1] & moving[1:]
        words = np.where(phase[:-1][ok] == 0, "Sail-out: MSI ", "Sail-in: MSI ")
        steps = {"lon": lon[:-1][ok], "lat": lat[:-1][ok], "lon1": lon[1:][ok],
                 "lat1": lat[1:][ok], "msi": msi[:-1][ok],
                 "info": np.char.add(np.char.add(words, np.char.mod("%.0f", msi[:-1][ok])),
                                     " %").astype(object)}
    return hv.Segments(pd.DataFrame(steps), kdims=[_LON, _LAT, "lon1", "lat1"],
                       vdims=[hv.Dimension("msi", label=label("msi")), "info"]).opts(
        color="msi", cmap="inferno", clim=(0.0, 50.0), colorbar=True, clabel=label("msi"),
        line_width=2.5, **_MAP_OPTS)


_MARKER_OPTS = {"marker": "triangle", "size": 16, "line_color": "black", **_MAP_OPTS}


def _marker(rows, column: str, value: str, info: str) -> pd.DataFrame:
    """One row per (lon, lat) of ``rows``, ``column`` holding ``value``, ``info`` its words."""
    return pd.DataFrame({"lon": np.array([p[0] for p in rows], float),
                         "lat": np.array([p[1] for p in rows], float),
                         column: np.array([value] * len(rows), object),
                         "info": np.array([info] * len(rows), object)})


def vessel_marker(position) -> hv.Points:
    """The vessel at the time under the cursor (nothing when there is no cursor)."""
    frame = _marker([] if position is None else [position], "what", "vessel",
                    "Vessel at the time under the pointer")
    return hv.Points(frame, kdims=[_LON, _LAT], vdims=["what", "info"]).opts(
        color=MARKER_COLOURS["vessel"], **_MARKER_OPTS)


def failure_marker(failure) -> hv.Points:
    """Where the selected trip first failed a criterion (nothing when it did not)."""
    rows = [failure] if failure is not None and np.isfinite(failure[0]) else []
    frame = _marker(rows, "failure", "first failure", "First failure of the trip")
    return hv.Points(frame, kdims=[_LON, _LAT], vdims=["failure", "info"]).opts(
        color=MARKER_COLOURS["first failure"], **_MARKER_OPTS)


# --------------------------------------------------------------------------------------------
# Window grid (Figure 10)
# --------------------------------------------------------------------------------------------
def _night(colour: str) -> str:
    """The colour darkened to 65 %: the grid's night shading."""
    rgb = [int(colour[i:i + 2], 16) for i in (1, 3, 5)]
    return "#" + "".join(f"{int(c * 0.65):02x}" for c in rgb)


def _block_cells(grid, name, offset, selected, local) -> pd.DataFrame:
    values = grid[name].values
    ok = grid[f"ok_{name}"].values.astype(bool)
    day = grid["daylight"].values.astype(bool).ravel()
    n, m = values.shape
    hours = grid["hour"].values
    dates = pd.DatetimeIndex(grid["date"].values)
    ii, jj = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    status = np.where(np.isnan(values), "no data", np.where(ok, "ok", "exceeded")).ravel()
    palette = pd.Series(GRID_COLOURS)
    colour = np.where(day, palette[status].values, palette.map(_night)[status].values)
    y0 = offset + (n - 1 - ii).astype(float)
    x = hours[jj].astype(float)
    chosen = np.zeros(n * m, bool)
    if selected is not None:
        chosen = (ii == selected[0]) & (hours[jj] == selected[1])
    title, limit_name, unit, decimals = _GRID_BLOCKS[name]
    limit = float(grid.attrs[limit_name])
    return pd.DataFrame({
        "x0": x - 0.5, "y0": y0, "x1": x + 0.5, "y1": y0 + 1.0, "colour": colour,
        "edge": np.where(chosen, "#000000", "#ffffff"), "edge_width": np.where(chosen, 3.0, 0.5),
        "block": f"{title} ≤ {limit:.{decimals}f} {unit}",
        "value": np.round(values.ravel(), 3), "date": dates[ii].strftime("%a %d %b"),
        "hour": np.char.add(np.char.add(np.char.zfill(hours[jj].astype(int).astype(str), 2),
                                        ":00 UTC"), local),
        "status": np.where(day, status, np.char.add(status.astype(str), ", night"))})


_CELL_COLUMNS = ("x0", "y0", "x1", "y1", "colour", "edge", "edge_width", "block", "value",
                 "date", "hour", "status")


def _cell_frame(grid, *, selected=None, zone=None) -> pd.DataFrame:
    """The cells of :func:`window_cells` as a table (one row per block, day and hour)."""
    if grid is None:
        return pd.DataFrame({c: [] for c in _CELL_COLUMNS})
    n = grid.sizes["date"]
    # the departure's local time beside UTC in the hover, e.g. "07:00 UTC (08:00 CET)"
    if zone and zone != "UTC":
        hours = (grid["hour"].values.astype(float) * 3.6e12).astype("timedelta64[ns]")
        when = grid["date"].values.astype("datetime64[ns]")[:, None] + hours[None, :]
        local = np.char.add(np.char.add(" (", local_clocks(when.ravel(), zone)), ")")
    else:
        local = np.full(n * grid.sizes["hour"], "")
    cells = pd.concat([_block_cells(grid, name, (2 - b) * (n + 1), selected, local)
                       for b, name in enumerate(_GRID_BLOCKS)], ignore_index=True)
    return cells.sort_values("edge_width", kind="stable")  # the outline drawn last


def window_cells(grid, *, selected=None, height=None, zone=None) -> hv.Rectangles:
    """The seed's Figure 10 as one element: three blocks of days (rows) × departure hours
    (columns) — bow heave at the site, max MSI Port → Site, max MSI Site → Port — each cell
    green within its limit, red above it, grey without data, darker at night.

    Parameters
    ----------
    grid : xarray.Dataset or None
        Output of :func:`owm_panel.windows.window_grid` (or the app's live grid).
    selected : tuple (day index, hour), optional
        Cell outlined in every block (the selected departure).
    height : int, optional
        Plot height [px]; by default it grows with the number of days.
    zone : str, optional
        The site's time zone (IANA name): the hover gives each departure's local time beside
        UTC.

    Returns
    -------
    hv.Rectangles
        One glyph, so that a change of limits redraws one glyph; it carries the plot's title,
        axes and size. :func:`window_titles` labels the blocks.

    Notes
    -----
    With ``n`` days, block ``b`` (0 at the top) occupies y ∈ [(2 − b)(n + 1), (2 − b)(n + 1) + n];
    day ``i`` of it spans y ∈ [offset + n − i − 1, offset + n − i] and hour ``h`` spans
    x ∈ [h − 0.5, h + 0.5]: :func:`grid_cell` inverts this for a click.
    """
    cells = _cell_frame(grid, selected=selected, zone=zone)
    limits = {}
    if grid is None:
        n, ticks = 1, [(0.5, "")]
    else:
        n = grid.sizes["date"]
        hours = grid["hour"].values.astype(float)
        if hours.size:  # the columns' edges: no empty band beside the last departure hour
            limits = {"xlim": (hours.min() - 0.5, hours.max() + 0.5)}
        dates = pd.DatetimeIndex(grid["date"].values)
        step = int(np.ceil(n / 10)) if n > 12 else 1  # a season: about ten labels per block
        ticks = [((2 - b) * (n + 1) + n - 1 - i + 0.5, d.strftime("%d %b"))
                 for b in range(3) for i, d in enumerate(dates) if i % step == 0]
    return hv.Rectangles(cells, kdims=list(_CELL_COLUMNS[:4]),
                         vdims=list(_CELL_COLUMNS[4:])).opts(
        color="colour", line_color="edge", line_width="edge_width",
        tools=["hover"], hover_tooltips=[("", "@block"), ("day", "@date"),
                                         ("departure", "@hour"), ("value", "@value"),
                                         ("", "@status")],
        title="Weather windows (Figure 10)", xlabel="Departure hour [UTC]", ylabel="",
        yticks=ticks, height=height or min(140 + 3 * 24 * n, 720), responsive=True,
        toolbar=None, **limits)


def window_titles(grid) -> hv.Labels:
    """The block titles of :func:`window_cells`, each with its limit (``≤ 25 %``)."""
    if grid is None:
        titles = {"x": np.array([]), "y": np.array([]), "text": np.array([], object)}
    else:
        n = grid.sizes["date"]
        texts = [f"{title} ≤ {float(grid.attrs[limit]):.{decimals}f} {unit}"
                 for title, limit, unit, decimals in _GRID_BLOCKS.values()]
        titles = {"x": np.full(3, float(grid["hour"].values[0]) - 0.5),
                  "y": np.array([(2 - b) * (n + 1) + n + 0.45 for b in range(3)]),
                  "text": np.array(texts, object)}
    return hv.Labels(pd.DataFrame(titles), kdims=["x", "y"],
                     vdims=["text"]).opts(
        text_align="left", text_baseline="bottom", text_font_size="10pt",
        text_font_style="bold")


def window_grid_plot(grid, *, selected=None, height=None, zone=None) -> hv.Overlay:
    """:func:`window_cells` with :func:`window_titles` (a static Figure 10, e.g. a report)."""
    return (window_cells(grid, selected=selected, height=height, zone=zone)
            * window_titles(grid)).opts(
        framewise=True, show_legend=False)


def grid_cell(grid, x: float, y: float) -> tuple[int, int] | None:
    """(day index, hour) of the cell of :func:`window_grid_plot` at (x, y), or None (between
    two blocks, or at an hour that is not a column of ``grid``)."""
    if grid is None:
        return None
    n = grid.sizes["date"]
    row = int(np.floor(y)) % (n + 1)
    if row >= n or not 0 <= y < 3 * (n + 1):
        return None  # the gap between two blocks
    hour = round(x)
    if hour not in {int(h) for h in grid["hour"].values}:
        return None
    return n - 1 - row, hour


# --------------------------------------------------------------------------------------------
# Calendar of a long plan (a season's hindcast)
# --------------------------------------------------------------------------------------------
#: Calendar cells by the share of the day's departures that are feasible: all, more than half,
#: some, none; grey when every departure of the day is unknown (no data).
CALENDAR_COLOURS = {"all": "#2ca25f", "most": "#a1d99b", "some": "#fdae6b", "none": "#de2d26",
                    "no data": "#bdbdbd"}
_WEEKDAYS = ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")
#: Height of a calendar row (a week) [px]: a label of 11 px with room around it.
CALENDAR_ROW_PX = 24
#: Longer plans are drawn as a calendar: beyond two weeks, three blocks of day rows no longer
#: fit a screen (or a printed page) at a readable row height.
CALENDAR_AFTER_DAYS = 14


def _calendar_days(evaluated) -> pd.DataFrame:
    """Per day of departure: its week (0 = the week of the first day, weeks start on Monday),
    weekday, departures, feasible and unknown ones."""
    dep = pd.DatetimeIndex(evaluated["departure"].values)
    day = dep.normalize()
    frame = pd.DataFrame({"day": day, "feasible": evaluated["feasible"].values.astype(bool),
                          "unknown": evaluated["unknown"].values.astype(bool)})
    table = frame.groupby("day").agg(n=("feasible", "size"), feasible=("feasible", "sum"),
                                     unknown=("unknown", "sum")).reset_index()
    monday = day.min() - pd.Timedelta(days=day.min().weekday())
    offset = (pd.DatetimeIndex(table["day"]) - monday).days.values
    table["week"], table["weekday"] = offset // 7, offset % 7
    return table


def window_calendar(evaluated, *, selected=None) -> hv.Overlay:
    """A long plan at a glance: one cell per day, weeks as rows (Monday first), coloured by the
    share of the day's departures that are feasible, labelled "feasible/departures".

    Parameters
    ----------
    evaluated : xarray.Dataset or None
        Judged trips (``departure``, ``feasible``, ``unknown`` per trip).
    selected : numpy.datetime64, optional
        A departure; its day is outlined.

    Returns
    -------
    hv.Overlay
        hv.Rectangles (the cells; day ``d`` of week ``w`` spans x ∈ [d, d + 1],
        y ∈ [−w − 1, −w]: :func:`calendar_departure` inverts this for a click) under
        hv.Labels (the counts). Unknown departures are never counted feasible.
    """
    columns = ("x0", "y0", "x1", "y1", "colour", "edge", "edge_width", "date", "text")
    if evaluated is None:
        cells = pd.DataFrame({c: [] for c in columns})
        weeks, ticks = 1, [(-0.5, "")]
    else:
        table = _calendar_days(evaluated)
        n, ok, unknown = (table[k].values for k in ("n", "feasible", "unknown"))
        kind = np.select([unknown == n, ok == n, 2 * ok > n, ok > 0],
                         ["no data", "all", "most", "some"], "none")
        chosen = np.zeros(len(table), bool)
        if selected is not None:
            chosen = (table["day"].values == np.datetime64(pd.Timestamp(selected).normalize(),
                                                          "ns"))
        x, y = table["weekday"].values.astype(float), -table["week"].values.astype(float)
        days = pd.DatetimeIndex(table["day"])
        text = [f"{a} of {b} departures feasible" + (f", {u} unknown" if u else "")
                for a, b, u in zip(ok, n, unknown, strict=True)]
        cells = pd.DataFrame({
            "x0": x, "y0": y - 1.0, "x1": x + 1.0, "y1": y,
            "colour": pd.Series(CALENDAR_COLOURS)[kind].values,
            "edge": np.where(chosen, "#000000", "#ffffff"),
            "edge_width": np.where(chosen, 3.0, 1.0), "date": days.strftime("%a %d %b %Y"),
            "text": text}).sort_values("edge_width", kind="stable")
        weeks = int(table["week"].max()) + 1
        first = days.min() - pd.Timedelta(days=days.min().weekday())
        ticks = [(-w - 0.5, (first + pd.Timedelta(weeks=w)).strftime("%d %b"))
                 for w in range(weeks)]
    rects = hv.Rectangles(cells, kdims=list(columns[:4]), vdims=list(columns[4:])).opts(
        color="colour", line_color="edge", line_width="edge_width", tools=["hover"],
        hover_tooltips=[("", "@date"), ("", "@text")],
        title="Feasible departures per day",
        xlabel="", ylabel="Week of", xticks=[(i + 0.5, d) for i, d in enumerate(_WEEKDAYS)],
        yticks=ticks, xaxis="top", xlim=(0, 7), ylim=(-weeks, 0),
        height=110 + CALENDAR_ROW_PX * weeks, responsive=True, toolbar=None)
    if evaluated is None:
        labels = pd.DataFrame({"x": [], "y": [], "count": []})
    else:
        labels = pd.DataFrame({"x": x + 0.5, "y": y - 0.5,
                               "count": [f"{a}/{b}" for a, b in zip(ok, n, strict=True)]})
    counts = hv.Labels(labels, kdims=["x", "y"], vdims=["count"]).opts(
        text_font_size="8pt", text_color="#222222")
    return rects * counts


def calendar_departure(evaluated, x: float, y: float):
    """The departure a click at (x, y) on :func:`window_calendar` selects: the first feasible
    one of that day, else its first; None outside the days."""
    if evaluated is None or not (0 <= x < 7 and y < 0):
        return None
    table = _calendar_days(evaluated)
    hit = table[(table["weekday"] == int(np.floor(x))) & (table["week"] == int(np.floor(-y)))]
    if hit.empty:
        return None
    dep = evaluated["departure"].values
    on_day = dep.astype("datetime64[D]") == np.datetime64(hit["day"].iloc[0], "D")
    feasible = on_day & evaluated["feasible"].values.astype(bool)
    return dep[np.nonzero(feasible if feasible.any() else on_day)[0][0]]


# --------------------------------------------------------------------------------------------
# Trip (Figures 8–9)
# --------------------------------------------------------------------------------------------
#: What a trip panel shows of a trip: these always, the speeds [kn] only for a trip sailed
#: with speed adaptation (:func:`trip_is_adapted`).
_TRIP_VALUES = ("bow_heave", "msi", "hs", "hs_sea", "hs_swell", "tp_swell", "dir_swell",
                "course")
_TRIP_SPEEDS = ("speed_through_water", "speed_over_ground", "planned_speed")


def trip_is_adapted(trip) -> bool:
    """Whether the trip was sailed with speed adaptation: only then do its results hold the
    legs' ``planned_speed`` beside the speed the skipper chose (:mod:`owm_panel.trips.adaptive`).
    """
    return trip is not None and "planned_speed" in trip.variables


def _trip_steps(trip):
    """Times, phases and values of the steps at sea (padding dropped); speeds in kn."""
    if trip is None:  # no steps: an empty trip sets no axis range
        return (np.array([], "datetime64[ns]"), np.array([], np.int8),
                {k: np.array([]) for k in _TRIP_VALUES})
    # Through ``variables``: ``trip[k]`` would build a DataArray with its coordinates for
    # each column, and the trip view takes these columns for every layer of a new trip.
    var = trip.variables
    keep = var["phase"].values >= 0
    values = {k: var[k].values[keep].astype(float) for k in _TRIP_VALUES}
    if trip_is_adapted(trip):
        values.update({k: var[k].values[keep].astype(float) / KNOT for k in _TRIP_SPEEDS})
    return var["time"].values[keep], var["phase"].values[keep], values


def phase_spans(trip) -> hv.VSpans:
    """The sail-out, operation and sail-in of a trip as shaded time spans: per phase present,
    its first and last step (``time``, ``time_end``), its name and its ``colour``."""
    t, phase, _ = _trip_steps(trip)
    codes = [c for c in PHASE_COLOURS if (phase == c).any()]
    first = [t[np.argmax(phase == c)] for c in codes]
    last = [t[phase.size - 1 - np.argmax(phase[::-1] == c)] for c in codes]
    # Typed columns even when empty: the first layer decides that the axis shows datetimes.
    return _trip_template("spans").clone({
        "time": np.array(first, "datetime64[ns]"), "time_end": np.array(last, "datetime64[ns]"),
        "phase": np.array([_PHASE_NAMES[c] for c in codes], object),
        "colour": np.array([PHASE_COLOURS[c] for c in codes], object)}).opts(
            # the trip's times: a shared time axis would otherwise keep the earliest start
            # of every trip shown
            **({"xlim": (t[0], t[-1])} if t.size else {}))


@functools.cache
def _trip_template(kind: str, dim: str = "", colour: str = "", what: str = ""):
    """An empty trip layer with its options: a trip's layers are its clones with the trip's
    columns (a clone keeps the options; ``.opts`` on each layer would resolve them anew for
    every trip shown). The time axis spans the data: every layer lies within the trip."""
    columns = {"time": np.array([], "datetime64[ns]")}
    if kind == "spans":
        columns.update(time_end=columns["time"], phase=np.array([], object),
                       colour=np.array([], object))
        return hv.VSpans(columns, kdims=[_TIME, "time_end"], vdims=["phase", "colour"],
                         datatype=["dictionary"]).opts(color="colour", alpha=0.35,
                                                       line_alpha=0, framewise=True)
    if kind == "failure":
        return hv.VLines(columns, kdims=[_TIME], datatype=["dictionary"]).opts(
            color="#d50000", line_width=2, line_dash="dotted")
    ydim = hv.Dimension(dim, label=_Y_LABELS.get(dim) or label(dim))
    columns[dim] = np.array([])
    if kind == "scatter":
        layer = hv.Scatter(columns, _TIME, ydim.clone(range=(0, 360)),
                           datatype=["dictionary"]).opts(size=3, color=colour, framewise=True)
    else:  # round joins: a miter join draws a spike where the line turns back
        layer = hv.Curve(columns, _TIME, ydim, datatype=["dictionary"]).opts(
            line_width=2, line_join="round", color=colour, framewise=True,
            line_dash="dashed" if kind in ("limit", "planned") else "solid",
            tools=[] if kind == "limit" else ["hover"])
    return layer.relabel(what) if what else layer


#: Per panel of :func:`trip_bodies`: per layer, its value dimension, the trip variable it
#: shows, its colour and label (the legend of the panels with several layers). The last
#: panel (speeds) only for an adapted trip.
_TRIP_LAYERS = (
    (("bow_heave", "bow_heave", "#1f77b4", None),),
    (("msi", "msi", "#6a3d9a", None),),
    (("hs", "hs", "#000000", "total"), ("hs", "hs_sea", "#2ca02c", "sea"),
     ("hs", "hs_swell", "#ff7f0e", "swell")),
    (("tp_swell", "tp_swell", "#ff7f0e", None),),
    (("direction", "dir_swell", "#ff7f0e", "swell from"),
     ("direction", "course", "#1f77b4", "vessel course")),
    (("speed", "speed_through_water", "#1f77b4", "through the water"),
     ("speed", "speed_over_ground", "#ff7f0e", "over ground"),
     ("speed", "planned_speed", "#7f7f7f", "planned (leg)")),
)
_Y_LABELS = {"hs": "Hs [m]", "direction": "Direction [°]", "speed": "Speed [kn]"}


def trip_bodies(trip) -> list:
    """The data of the panels of :func:`trip_panels` (curves, no shading or limits)."""
    t, _, values = _trip_steps(trip)
    out = []
    for layers in _TRIP_LAYERS[:trip_panel_count(trip)]:
        body = None
        for dim, key, colour, what in layers:
            kind = ("scatter" if dim == "direction" else "planned" if key == "planned_speed"
                    else "curve")
            layer = _trip_template(kind, dim, colour, what or "").clone(
                {"time": t, dim: values[key]})
            body = layer if body is None else body * layer
        out.append(body)
    return out


def trip_panel_count(trip) -> int:
    """Panels of :func:`trip_panels` for ``trip``: five, six with speed adaptation."""
    return len(_TRIP_LAYERS) if trip_is_adapted(trip) else len(_TRIP_LAYERS) - 1


def trip_panels(trip) -> list[hv.Overlay]:
    """The seed's Figures 8–9 for one trip: bow heave, MSI, Hs (sea, swell, total), swell Tp,
    directions (swell coming-from and vessel course), with the phases shaded; for a trip sailed
    with speed adaptation also its speeds through the water and over ground against the legs'
    planned speed.

    Parameters
    ----------
    trip : xarray.Dataset or None
        One trip of a trips dataset (dims ``step``; ``time, phase, bow_heave, msi, hs,
        hs_sea, hs_swell, tp_swell, dir_swell, course``; adapted: also
        ``speed_through_water, speed_over_ground, planned_speed`` [m/s]).

    Returns
    -------
    list of hv.Overlay
        Five or six panels on one time axis (:func:`phase_spans` under :func:`trip_bodies`).
        Limits and the first failure are drawn by :func:`trip_marks` (they change with the
        criteria, the data do not).
    """
    return [panel.opts(**trip_panel_options(i)) for i, panel in enumerate(trip_layers(trip))]


def trip_layers(trip) -> list[hv.Overlay]:
    """The panels of :func:`trip_panels` without their plot options (for maps that carry
    them, set once)."""
    spans = phase_spans(trip)
    return [spans * body for body in trip_bodies(trip)]


#: Title and y label of each panel of :func:`trip_panels`.
_TRIP_PANELS = (("Bow heave at the transfer point", label("bow_heave")),
                ("Motion sickness incidence (2 h)", label("msi")),
                ("Significant wave height (sea and swell)", "Hs [m]"),
                ("Swell peak period", label("tp_swell")),
                ("Swell direction and vessel course", "Direction [°]"),
                ("Speed through the water (speed adaptation)", "Speed [kn]"))
#: Height of a trip panel [px], and what the bottom panel adds for the time axis.
TRIP_PANEL_HEIGHT, _TIME_AXIS_HEIGHT = 160, 50


def _align_frames(plot, element):
    """The same room left of every trip panel's frame, whatever its tick labels' widths: the
    stacked panels' time axes line up."""
    plot.state.min_border_left = 75


def trip_panel_options(i: int, *, time_axis: bool = True) -> dict:
    """Plot options of panel ``i`` of :func:`trip_panels` (also for overlays built on it).

    ``time_axis=False`` leaves out the time axis: the panels of one trip stacked on a shared
    time axis show its ticks and labels once, under the last panel.
    """
    title, ylabel = _TRIP_PANELS[i]
    opts = {"title": title, "ylabel": ylabel, "xlabel": "Time [UTC]",
            "height": TRIP_PANEL_HEIGHT + (_TIME_AXIS_HEIGHT if time_axis else 0),
            "responsive": True, "framewise": True, "legend_position": "right",
            "show_legend": i >= 2, "hooks": [_align_frames],
            "active_tools": ["pan"]}  # the wheel scrolls the page
    if not time_axis:
        opts["xaxis"] = None
    return opts


def trip_marks(trip, verdict) -> list[hv.Overlay]:
    """Limits (dashed red, over the phases they apply to) and the first failure (a red
    vertical line) for the bow-heave and MSI panels of :func:`trip_panels`.

    Parameters
    ----------
    trip : xarray.Dataset or None
        The trip (for the phases' times).
    verdict : dict
        ``limits`` (MSI out [%], bow heave [m], MSI in [%]), ``failure`` and ``failure_time``
        (see :class:`owm_panel.app.state.PlanState`).
    """
    t, phase, _ = _trip_steps(trip)
    ((bow,), bow_failure), ((out, back), msi_failure) = trip_mark_values(
        verdict if trip is not None else {})

    def limit_line(codes_limits, name):
        # the panel's own quantity: a limit never widens another panel's axis
        xs, ys = [], []
        for code, value in codes_limits:
            inside = np.nonzero(phase == code)[0]
            if inside.size and np.isfinite(value):
                xs += [t[inside[0]], t[inside[-1]], np.datetime64("NaT")]
                ys += [value, value, np.nan]
        return _trip_template("limit", name, "#d50000").clone(
            {"time": np.array(xs, dtype="datetime64[ns]"), name: np.array(ys, dtype=float)})

    def failure_line(when):
        return _trip_template("failure").clone(
            {"time": np.array([] if when is None else [when], "datetime64[ns]")})

    return [limit_line([(1, bow)], "bow_heave") * failure_line(bow_failure),
            limit_line([(0, out), (2, back)], "msi") * failure_line(msi_failure)]


def trip_pointer_layer() -> hv.VLines:
    """An empty layer on the trip panels' time axis, drawn once (it carries the pointer)."""
    return _trip_template("failure").clone()


def trip_mark_values(verdict) -> list[tuple]:
    """What :func:`trip_marks` draws of a verdict, per panel with limits (bow heave, MSI):
    its limits, and the first failure's time if the failure is that panel's (else None)."""
    limits = verdict.get("limits", (np.nan,) * 3)
    failure = verdict.get("failure", "")
    return [((limits[1],), verdict["failure_time"] if failure.startswith("operation") else None),
            ((limits[0], limits[2]),
             verdict["failure_time"] if failure.startswith("sail-") else None)]


# --------------------------------------------------------------------------------------------
# Comparison (Figures 11–12) and ensembles
# --------------------------------------------------------------------------------------------
def comparison_bars(calibration) -> hv.Bars:
    """The seed's Figure 11: per pair of limits (MSI, bow heave), the shares of trips both
    planners accept (true positives, grey) and on which they disagree (false positives and
    false negatives, coloured), stacked. [%]"""
    kinds = ("true positive", "false positive", "false negative")
    if calibration is None:  # one zero bar: an empty stacked Bars cannot be drawn
        frame = pd.DataFrame({"pair": ["no results"] * 3, "kind": kinds, "share": [0.0] * 3})
    else:
        msi = calibration["msi_limit"].values
        bow = calibration["bow_heave_limit"].values
        rows = []
        for i, a in enumerate(msi):
            for j, b in enumerate(bow):
                pair = f"{a:g}% / {b:.1f} m"
                for kind in kinds:
                    rows.append((pair, kind, 100 * float(
                        calibration[kind.replace(" ", "_")].values[i, j])))
        frame = pd.DataFrame(rows, columns=["pair", "kind", "share"])
    return hv.Bars(frame, kdims=[hv.Dimension("pair", label="MSI limit / bow-heave limit"),
                                 "kind"],
                   vdims=[hv.Dimension("share", label="Trips [%]")]).opts(
        stacked=True, cmap={"true positive": "#9e9e9e", "false positive": "#ef6c00",
                            "false negative": "#1e88e5"}, xrotation=90, height=380,
        responsive=True, tools=["hover"], legend_position="top", legend_cols=3,
        title="Motion planner vs calibrated Hs planner (Figure 11)", framewise=True,
        active_tools=["pan"])


def monthly_bars(monthly) -> hv.Bars:
    """The seed's Figure 12: monthly success rates of both planners. [%]"""
    if monthly is None:
        frame = pd.DataFrame({"month": ["no results"] * 2, "planner": ["motions",
                                                                        "Hs thresholds"],
                              "rate": [0.0, 0.0]})
    else:
        months = [str(m) for m in monthly["month"].values]
        frame = pd.DataFrame({
            "month": months * 2,
            "planner": ["motions"] * len(months) + ["Hs thresholds"] * len(months),
            "rate": np.concatenate([monthly["success_rate_motion"].values,
                                    monthly["success_rate_hs"].values]) * 100})
    return hv.Bars(frame, kdims=["month", "planner"],
                   vdims=[hv.Dimension("rate", label="Success rate [%]", range=(0, 100))]).opts(
        cmap={"motions": "#6a3d9a", "Hs thresholds": "#9e9e9e"}, height=300, responsive=True,
        tools=["hover"], title="Monthly success rate of both planners (Figure 12)",
        active_tools=["pan"],
        framewise=True, xlabel="")


def probability_plot(probability) -> hv.Overlay:
    """Ensemble probability of success per departure (share of members feasible). [%]"""
    if probability is None:
        t, p = np.array([], "datetime64[ns]"), np.array([])
        title = "Probability of success (no ensemble members in the data)"
    else:
        t = probability["departure"].values
        if t.ndim > 1:  # one row per member, all alike: the departures of the first
            t = t[0]
        p = 100 * probability["probability_of_success"].values.astype(float)
        title = (f"Probability of success per departure "
                 f"({int(probability.attrs['n_members'])} members)")
    dim = hv.Dimension("probability", label="P(success) [%]", range=(0, 100))
    return (hv.Curve((t, p), hv.Dimension("departure", label="Departure [UTC]"), dim)
            * hv.Scatter((t, p), hv.Dimension("departure", label="Departure [UTC]"),
                         dim).opts(size=6, tools=["hover"], framewise=True)).opts(
        title=title, height=260, responsive=True, framewise=True, active_tools=["pan"])


# --------------------------------------------------------------------------------------------
# Route choice and validation (issue 10)
# --------------------------------------------------------------------------------------------
def alternative_routes(alternatives) -> hv.Path:
    """The scenario's candidate routes (``route.alternatives``) as dashed lines on the map.

    Parameters
    ----------
    alternatives : sequence of routes, each a sequence of [lon °E, lat °N, speed kn]
        Empty: an empty element.
    """
    paths = []
    for i, pts in enumerate(alternatives or []):
        a = _points(pts)
        paths.append({"lon": a[:, 0], "lat": a[:, 1], "route": f"alternative {i + 1}",
                      "info": f"Alternative route {i + 1}"})
    return hv.Path(paths, kdims=[_LON, _LAT], vdims=["route", "info"]).opts(
        color="#1a1a1a", line_dash="dashed", line_width=2.5, alpha=0.8, **_MAP_OPTS)


_VALIDATION = {"bow_heave": ("Significant bow heave", "m"), "msi": ("MSI (2 h)", "%"),
               "heave": ("Significant heave", "m")}


def validation_scatter(stats, predicted, quantity="bow_heave") -> hv.Overlay:
    """Predicted against measured values per window of a motion log, with the 1:1 line
    (windows whose prediction is unknown are left out).

    Parameters
    ----------
    stats : xarray.Dataset or None
        :func:`owm_panel.validation.window_statistics` of the log.
    predicted : xarray.Dataset or None
        :func:`owm_panel.validation.predict_windows` of the same windows.
    quantity : {"bow_heave", "msi", "heave"}
    """
    title, unit = _VALIDATION[quantity]
    mdim = hv.Dimension("measured", label=f"Measured [{unit}]")
    pdim = hv.Dimension("predicted", label=f"Predicted [{unit}]")
    if stats is None or predicted is None:
        m, p, t = np.array([]), np.array([]), np.array([], "datetime64[ns]")
    else:
        ok = ~predicted["state_unknown"].values.astype(bool)
        m = stats[quantity].values[ok].astype(float)
        p = predicted[quantity].values[ok].astype(float)
        t = stats["time"].values[ok]
    top = float(np.nanmax(np.concatenate([m, p, [0.0]]))) * 1.1 or 1.0
    frame = pd.DataFrame({"measured": m, "predicted": p,
                          "time": pd.DatetimeIndex(t).strftime("%Y-%m-%d %H:%M")})
    points = hv.Scatter(frame, mdim, [pdim, "time"]).opts(
        size=8, color="#6a3d9a", tools=["hover"], framewise=True)
    line = hv.Curve(([0.0, top], [0.0, top]), mdim, pdim).opts(
        color="#9e9e9e", line_dash="dashed", framewise=True)
    return (line * points).opts(title=f"{title}: predicted vs measured", width=440,
                                height=340, xlim=(0, top), ylim=(0, top), framewise=True,
                                show_legend=False)
