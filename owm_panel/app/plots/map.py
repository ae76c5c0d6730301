"""The map: bathymetry, coastline, the route coloured by leg speed (its waypoints dragged to
edit it), candidate routes, the selected trip's track coloured by MSI, the vessel at the
pointer's time and the trip's first failure, in one figure with one hover tool."""

from __future__ import annotations

import numpy as np
import pandas as pd
from bokeh.models import (
    ColorBar,
    ColumnDataSource,
    HoverTool,
    LinearColorMapper,
    PointDrawTool,
    Range1d,
)
from bokeh.palettes import Blues256, Inferno256, Plasma256

from ...nomenclature import label
from .figure import columns, new_figure, on_tap

__all__ = ["LEG_SPEED_RANGE", "MARKER_COLOURS", "MapPlot", "alternative_route_columns",
           "bathymetry_columns", "failure_marker_columns", "leg_colours", "new_plan_columns",
           "place_columns", "route_leg_columns", "trip_track_columns", "vessel_marker_columns",
           "waypoint_columns"]

#: Map markers: the vessel at the cursor time and the selected trip's first failure.
MARKER_COLOURS = {"vessel": "#00c853", "first failure": "#d50000"}
#: Leg colours by speed over ground, 0–30 kn (Bokeh's Plasma palette, as the legend under the
#: map draws them).
LEG_SPEED_RANGE = (0.0, 30.0)
#: Depth colours [m] (Blues, the deep water dark) and the track's MSI colours [%].
DEPTH_RANGE, MSI_RANGE = (0.0, 30.0), (0.0, 50.0)


def bathymetry_columns(bathymetry) -> dict:
    """Still-water depth [m] per cell of the bathymetry's rectilinear grid (``left``,
    ``right``, ``bottom``, ``top`` [°]; land NaN, drawn by the coastline) and the depth in
    words for the map's hover ("Depth 14 m").

    Parameters
    ----------
    bathymetry : xarray.Dataset
        ``elevation`` [m] (negative below sea level) on ascending ``latitude``, ``longitude``.
    """
    lon = bathymetry["longitude"].values.astype(float)
    lat = bathymetry["latitude"].values.astype(float)

    def edges(c):  # cell edges halfway between the centres
        mid = (c[1:] + c[:-1]) / 2 if c.size > 1 else np.array([], float)
        first = c[0] - (mid[0] - c[0] if mid.size else 0.005)
        last = c[-1] + (c[-1] - mid[-1] if mid.size else 0.005)
        return np.r_[first, mid, last]

    ex, ey = edges(lon), edges(lat)
    depth = -bathymetry["elevation"].values.astype(float)
    depth = np.where(depth > 0, depth, np.nan).ravel()  # rows: latitude
    words = np.where(np.isnan(depth), "Land", np.char.add(np.char.add(
        "Depth ", np.char.mod("%.0f", np.nan_to_num(depth))), " m"))
    jj, ii = np.meshgrid(np.arange(lon.size), np.arange(lat.size))
    jj, ii = jj.ravel(), ii.ravel()
    return columns({"left": ex[jj], "right": ex[jj + 1], "bottom": ey[ii], "top": ey[ii + 1],
                    "depth": depth, "info": words.astype(object)})


def _points(points) -> np.ndarray:
    return np.asarray(points, dtype=float).reshape(-1, 3)


def leg_colours(speeds) -> list[str]:
    """The colour of a leg of each speed [kn] on the map (Plasma over :data:`LEG_SPEED_RANGE`)."""
    lo, hi = LEG_SPEED_RANGE
    index = np.clip((np.asarray(speeds, float) - lo) / (hi - lo) * 256, 0, 255).astype(int)
    return [Plasma256[i] for i in np.atleast_1d(index)]


def route_leg_columns(points, *, back=None) -> dict:
    """The route's legs (``lon``, ``lat`` → ``lon1``, ``lat1``) with their speed over ground
    ``speed_kn`` [kn] and its ``colour`` (:func:`leg_colours`), each named for the map's hover
    ("Leg 2: 21 kn", "Way back, leg 1: 20 kn"; legs counted from 1).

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
    return columns(frame.astype({c: float for c in ("lon", "lat", "lon1", "lat1", "speed_kn")}))


def waypoint_columns(points) -> dict:
    """The route's waypoints (``lon``, ``lat`` [°], ``speed_kn`` [kn]): drag them to edit it."""
    pts = _points(points)
    return columns({"lon": pts[:, 0], "lat": pts[:, 1], "speed_kn": pts[:, 2]})


def new_plan_columns(rows) -> dict:
    """The new plan's port and site: ``rows`` of (lon [°E], lat [°N], place), place "new
    port" or "new site", with their ring ``colour`` and their words for the hover."""
    rows = list(rows)
    return columns({"lon": np.array([r[0] for r in rows], float),
                    "lat": np.array([r[1] for r in rows], float),
                    "place": np.array([r[2] for r in rows], object),
                    "colour": np.array([{"new port": "#444444", "new site": "#ff7f0e"}[r[2]]
                                        for r in rows], object),
                    "info": np.array([f"New plan's {r[2].split()[-1]}" for r in rows], object)})


def place_columns(points) -> dict:
    """Port (first waypoint) and turbine (last waypoint) markers."""
    pts = _points(points)
    if len(pts) == 0:
        pts = np.zeros((0, 3))
        places = []
    else:
        pts, places = pts[[0, -1]], ["port", "turbine"]
    return columns({"lon": pts[:, 0], "lat": pts[:, 1], "place": np.array(places, object),
                    "colour": np.array([{"port": "#444444", "turbine": "#ff7f0e"}[p]
                                        for p in places], object),
                    "info": np.array([p.capitalize() for p in places], object)})


def trip_track_columns(trip) -> dict:
    """The selected trip's track: each transit step from (``lon``, ``lat``) to (``lon1``,
    ``lat1``) with its ``msi`` [%], named for the map's hover ("Sail-out: MSI 23 %")."""
    if trip is None:
        steps = {c: np.array([], float) for c in ("lon", "lat", "lon1", "lat1", "msi")}
        steps["info"] = np.array([], object)
        return columns(steps)
    var = trip.variables  # not trip[k]: a DataArray with its coordinates per column
    keep = var["phase"].values >= 0
    lon, lat = var["lon"].values[keep], var["lat"].values[keep]
    msi = var["msi"].values[keep].astype(float)
    phase = var["phase"].values[keep]
    moving = phase != 1
    ok = moving[:-1] & moving[1:]
    words = np.where(phase[:-1][ok] == 0, "Sail-out: MSI ", "Sail-in: MSI ")
    return columns({"lon": lon[:-1][ok], "lat": lat[:-1][ok], "lon1": lon[1:][ok],
                    "lat1": lat[1:][ok], "msi": msi[:-1][ok],
                    "info": np.char.add(np.char.add(words, np.char.mod("%.0f", msi[:-1][ok])),
                                        " %").astype(object)})


def _marker(rows, column: str, value: str, info: str) -> dict:
    """One row per (lon, lat) of ``rows``, ``column`` holding ``value``, ``info`` its words."""
    return columns({"lon": np.array([p[0] for p in rows], float),
                    "lat": np.array([p[1] for p in rows], float),
                    column: np.array([value] * len(rows), object),
                    "info": np.array([info] * len(rows), object)})


def vessel_marker_columns(position) -> dict:
    """The vessel at the time under the pointer (nothing when there is no pointer)."""
    return _marker([] if position is None else [position], "what", "vessel",
                   "Vessel at the time under the pointer")


def failure_marker_columns(failure) -> dict:
    """Where the selected trip first failed a criterion (nothing when it did not)."""
    rows = [failure] if failure is not None and np.isfinite(failure[0]) else []
    return _marker(rows, "failure", "first failure", "First failure of the trip")


def alternative_route_columns(alternatives) -> dict:
    """The scenario's candidate routes (``route.alternatives``) as lines (``lon``, ``lat``:
    one list per route)."""
    routes = [_points(p) for p in alternatives or []]
    # lists of arrays: routes of different lengths are no 2-d array
    return {"lon": [a[:, 0] for a in routes], "lat": [a[:, 1] for a in routes],
            "info": np.array([f"Alternative route {i + 1}" for i in range(len(routes))], object)}


def _land_columns(polygons) -> dict:
    """Land polygons ``[[outer, *holes], …]`` of (n, 2) arrays (lon, lat) [°E, °N], as Bokeh's
    multi-polygons (one polygon with its holes per item)."""
    xs = [[[np.asarray(r)[:, 0] for r in rings]] for rings in polygons]
    ys = [[[np.asarray(r)[:, 1] for r in rings]] for rings in polygons]
    return {"xs": xs, "ys": ys}


class MapPlot:
    """The map of a plan, drawn once per bathymetry (or constant depth) and frame; its
    layers' data replaced as the route, the selection or the new plan's points change.

    Parameters
    ----------
    route : sequence of [lon °E, lat °N, speed kn]
        Waypoints Port → Site.
    bathymetry : xarray.Dataset or None
        Depth coloured with its bar below the map; None: a constant depth (no mesh).
    coastline : sequence of polygons
        Land (:func:`_land_columns`).
    xlim, ylim : (float, float)
        The map's extent [°E], [°N], fixed.
    frame_width, frame_height : int
        The frame's size [px] (equal distances on both axes are the caller's choice).
    title : str
    add : bool
        Whether a click adds a waypoint (off while a click picks the new plan's points).
    compact : bool
        The toolbar above the map (a phone) instead of at its right.
    """

    def __init__(self, route, *, bathymetry, coastline, xlim, ylim, frame_width, frame_height,
                 title, add=True, compact=False, back=None, alternatives=None):
        fig = new_figure(title=title, height=frame_height, width=frame_width,
                         x_axis_label="Longitude [°E]", y_axis_label="Latitude [°N]",
                         x_range=Range1d(*xlim), y_range=Range1d(*ylim),
                         toolbar_location="above" if compact else "right")
        fig.update(frame_width=frame_width, frame_height=frame_height)
        named = []  # the layers the hover names (their ``info``)
        if bathymetry is not None:
            # Bokeh's Blues run dark to light: reversed, the deep water is the dark one
            depth = LinearColorMapper(palette=Blues256[::-1], low=DEPTH_RANGE[0],
                                      high=DEPTH_RANGE[1], nan_color=(0, 0, 0, 0))
            mesh = ColumnDataSource(data=bathymetry_columns(bathymetry))
            # each cell's edge in its own colour: anti-aliased edges left light seams
            shade = {"field": "depth", "transform": depth}
            named.append(fig.quad(left="left", right="right", bottom="bottom", top="top",
                                  source=mesh, fill_color=shade, line_color=shade,
                                  line_width=1))
            fig.add_layout(ColorBar(color_mapper=depth, title="Depth [m]",
                                    orientation="horizontal", height=10), "below")
        fig.multi_polygons("xs", "ys", source=ColumnDataSource(data=_land_columns(coastline)),
                           fill_color="#e8dcc0", line_color="#9c8b62", line_width=0.7)
        self._alternatives = ColumnDataSource(data=alternative_route_columns(alternatives))
        named.append(fig.multi_line("lon", "lat", source=self._alternatives, color="#1a1a1a",
                                    line_dash="dashed", line_width=2.5, alpha=0.8))
        self._legs = ColumnDataSource(data=route_leg_columns(route, back=back))
        named.append(fig.segment("lon", "lat", "lon1", "lat1", source=self._legs,
                                 color="colour", line_width=9, alpha=0.7))
        msi = LinearColorMapper(palette=Inferno256, low=MSI_RANGE[0], high=MSI_RANGE[1])
        self._track = ColumnDataSource(data=trip_track_columns(None))
        named.append(fig.segment("lon", "lat", "lon1", "lat1", source=self._track,
                                 line_width=2.5, color={"field": "msi", "transform": msi}))
        fig.add_layout(ColorBar(color_mapper=msi, title=label("msi"), width=10), "right")
        self._vessel = ColumnDataSource(data=vessel_marker_columns(None))
        self._failure = ColumnDataSource(data=failure_marker_columns(None))
        for source, colour in ((self._vessel, MARKER_COLOURS["vessel"]),
                               (self._failure, MARKER_COLOURS["first failure"])):
            named.append(fig.scatter("lon", "lat", source=source, marker="triangle", size=16,
                                     color=colour, line_color="black"))
        self._places = ColumnDataSource(data=place_columns(route))
        named.append(fig.scatter("lon", "lat", source=self._places, marker="square", size=14,
                                 color="colour"))
        self._picked = ColumnDataSource(data=new_plan_columns([]))
        named.append(fig.scatter("lon", "lat", source=self._picked, marker="circle", size=16,
                                 fill_alpha=0.0, line_width=3, line_color="colour"))
        # no hover: the legs under the points name their speeds
        self.waypoints = ColumnDataSource(data=waypoint_columns(route))
        points = fig.scatter("lon", "lat", source=self.waypoints, size=11, color="white",
                             line_color="black", line_width=1.5)
        draw = PointDrawTool(renderers=[points], add=add, drag=True, empty_value=0.0)
        # One hover for the whole map, each layer naming the nearest item under the pointer
        # in words: a track's steps a minute apart would stack a dozen lines.
        fig.add_tools(draw, HoverTool(renderers=named, tooltips=[("", "@info")], limit=1))
        fig.toolbar.active_drag = draw
        self.figure = fig

    def show_route(self, route, *, back=None) -> None:
        """Draw another route (its legs, waypoints, port and turbine)."""
        self._legs.data = route_leg_columns(route, back=back)
        self._places.data = place_columns(route)
        self.waypoints.data = waypoint_columns(route)

    def show_alternatives(self, alternatives) -> None:
        self._alternatives.data = alternative_route_columns(alternatives)

    def show_trip(self, trip) -> None:
        """Draw the selected trip's track (None: no track)."""
        self._track.data = trip_track_columns(trip)

    def show_vessel(self, position) -> None:
        """Put the vessel at ``position`` (lon, lat) [°] (None: no vessel)."""
        self._vessel.data = vessel_marker_columns(position)

    def show_failure(self, failure) -> None:
        """Mark the trip's first failure at ``failure`` (lon, lat) [°] (None: none)."""
        self._failure.data = failure_marker_columns(failure)

    def show_new_plan(self, rows) -> None:
        """Ring the new plan's port and site (:func:`new_plan_columns`)."""
        self._picked.data = new_plan_columns(rows)

    def on_draw(self, callback) -> None:
        """Call ``callback(lon, lat)`` with the waypoints' coordinates after each change of
        them (a drag or an added point in the browser, or :meth:`show_route`)."""
        self.waypoints.on_change("data", lambda attr, old, new: callback(
            list(new.get("lon", [])), list(new.get("lat", []))))

    def on_tap(self, callback) -> None:
        """Call ``callback(lon, lat)`` with the coordinates of a click on the map."""
        on_tap(self.figure, callback)
