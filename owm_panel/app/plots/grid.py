"""The window grid (the seed's Figure 10) and, for a long plan, its calendar of days."""

from __future__ import annotations

import numpy as np
import pandas as pd
from bokeh.models import ColumnDataSource, FixedTicker, HoverTool, Range1d

from ...local_time import local_clocks
from .figure import columns, new_figure, on_tap

__all__ = ["CALENDAR_AFTER_DAYS", "CALENDAR_COLOURS", "CALENDAR_ROW_PX", "GRID_COLOURS",
           "CalendarPlot", "WindowGridPlot", "calendar_departure", "grid_cell",
           "window_calendar", "window_grid_plot"]

#: Window-grid cells: within the limit, above it, no data (darker at night).
GRID_COLOURS = {"ok": "#2ca25f", "exceeded": "#de2d26", "no data": "#bdbdbd"}
_GRID_BLOCKS = {
    "bow_heave_site": ("Bow heave at the site", "bow_heave_limit", "m", 2),
    "msi_max_out": ("Max MSI Port → Site", "msi_sail_out_limit", "%", 0),
    "msi_max_in": ("Max MSI Site → Port", "msi_sail_in_limit", "%", 0),
}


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
    """The cells of :class:`WindowGridPlot` as a table (one row per block, day and hour)."""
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


def _grid_ticks(grid):
    """The day labels of the blocks' rows: about ten per block for a season."""
    if grid is None:
        return {0.5: ""}
    n = grid.sizes["date"]
    dates = pd.DatetimeIndex(grid["date"].values)
    step = int(np.ceil(n / 10)) if n > 12 else 1
    return {(2 - b) * (n + 1) + n - 1 - i + 0.5: d.strftime("%d %b")
            for b in range(3) for i, d in enumerate(dates) if i % step == 0}


def window_title_columns(grid) -> dict:
    """The block titles of :class:`WindowGridPlot`, each with its limit (``≤ 25 %``)."""
    if grid is None:
        return columns({"x": np.array([]), "y": np.array([]), "text": np.array([], object)})
    n = grid.sizes["date"]
    texts = [f"{title} ≤ {float(grid.attrs[limit]):.{decimals}f} {unit}"
             for title, limit, unit, decimals in _GRID_BLOCKS.values()]
    return columns({"x": np.full(3, float(grid["hour"].values[0]) - 0.5),
                    "y": np.array([(2 - b) * (n + 1) + n + 0.45 for b in range(3)]),
                    "text": np.array(texts, object)})


def _set_ticks(axis, ticks: dict) -> None:
    axis.ticker = FixedTicker(ticks=list(ticks))
    axis.major_label_overrides = {float(k): v for k, v in ticks.items()}


class WindowGridPlot:
    """The seed's Figure 10: three blocks of days (rows) × departure hours (columns) — bow
    heave at the site, max MSI Port → Site, max MSI Site → Port — each cell green within its
    limit, red above it, grey without data, darker at night; the selected departure outlined
    in every block.

    Parameters
    ----------
    grid : xarray.Dataset or None
        Output of :func:`owm_panel.windows.window_grid` (or the app's live grid), at the
        hours to show (:func:`owm_panel.windows.departure_columns`).
    selected : tuple (day index, hour), optional
        Cell outlined in every block (the selected departure).
    height : int, optional
        Plot height [px]; by default it grows with the number of days.
    zone : str, optional
        The site's time zone (IANA name): the hover gives each departure's local time beside
        UTC.

    Notes
    -----
    With ``n`` days, block ``b`` (0 at the top) occupies y ∈ [(2 − b)(n + 1), (2 − b)(n + 1) + n];
    day ``i`` of it spans y ∈ [offset + n − i − 1, offset + n − i] and hour ``h`` spans
    x ∈ [h − 0.5, h + 0.5]: :func:`grid_cell` inverts this for a click. The axes are fixed by
    the grid's shape: a grid of another shape is a new plot.
    """

    def __init__(self, grid, *, selected=None, height=None, zone=None):
        n = 1 if grid is None else grid.sizes["date"]
        hours = np.array([0.0]) if grid is None else grid["hour"].values.astype(float)
        if hours.size == 0:
            hours = np.array([0.0])
        fig = new_figure(title="Weather windows (Figure 10)",
                         x_axis_label="Departure hour [UTC]", tools=(),
                         toolbar_location=None, height=height or min(140 + 3 * 24 * n, 720),
                         # the columns' edges: no empty band beside the last departure hour
                         x_range=Range1d(hours.min() - 0.5, hours.max() + 0.5),
                         y_range=Range1d(-0.2, 3 * (n + 1) + 0.2))
        fig.xgrid.visible = fig.ygrid.visible = False
        fig.xaxis.ticker = FixedTicker(ticks=[float(h) for h in hours])
        _set_ticks(fig.yaxis, _grid_ticks(grid))
        self._zone = zone
        self._cells = ColumnDataSource(data=columns(_cell_frame(grid, selected=selected,
                                                                zone=zone)))
        self._titles = ColumnDataSource(data=window_title_columns(grid))
        cells = fig.quad(left="x0", right="x1", bottom="y0", top="y1", source=self._cells,
                         fill_color="colour", line_color="edge", line_width="edge_width")
        fig.text("x", "y", text="text", source=self._titles, text_align="left",
                 text_baseline="bottom", text_font_size="10pt", text_font_style="bold")
        fig.add_tools(HoverTool(renderers=[cells], tooltips=[
            ("", "@block"), ("day", "@date"), ("departure", "@hour"), ("value", "@value"),
            ("", "@status")]))
        self.figure = fig

    def update(self, grid, *, selected=None) -> None:
        """Draw another grid of the same shape (new limits, a new run) or selection."""
        self._cells.data = columns(_cell_frame(grid, selected=selected, zone=self._zone))
        self._titles.data = window_title_columns(grid)

    def on_tap(self, callback) -> None:
        """Call ``callback(x, y)`` with the data coordinates of a click on the plot."""
        on_tap(self.figure, callback)


def window_grid_plot(grid, *, selected=None, height=None, zone=None):
    """:class:`WindowGridPlot`'s figure (a static Figure 10, e.g. a report)."""
    return WindowGridPlot(grid, selected=selected, height=height, zone=zone).figure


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


def _calendar_frames(evaluated, selected):
    """The calendar's cells and their counts, and the week labels of its rows."""
    columns_ = ("x0", "y0", "x1", "y1", "colour", "edge", "edge_width", "date", "text")
    if evaluated is None:
        return (pd.DataFrame({c: [] for c in columns_}),
                pd.DataFrame({"x": [], "y": [], "count": []}), 1, {-0.5: ""})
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
        "text": text}).sort_values("edge_width", kind="stable")  # the outline drawn last
    counts = pd.DataFrame({"x": x + 0.5, "y": y - 0.5,
                           "count": [f"{a}/{b}" for a, b in zip(ok, n, strict=True)]})
    weeks = int(table["week"].max()) + 1
    first = days.min() - pd.Timedelta(days=days.min().weekday())
    ticks = {-w - 0.5: (first + pd.Timedelta(weeks=w)).strftime("%d %b") for w in range(weeks)}
    return cells, counts, weeks, ticks


class CalendarPlot:
    """A long plan at a glance: one cell per day, weeks as rows (Monday first), coloured by
    the share of the day's departures that are feasible, labelled "feasible/departures".

    Parameters
    ----------
    evaluated : xarray.Dataset or None
        Judged trips (``departure``, ``feasible``, ``unknown`` per trip).
    selected : numpy.datetime64, optional
        A departure; its day is outlined.

    Notes
    -----
    Day ``d`` of week ``w`` spans x ∈ [d, d + 1], y ∈ [−w − 1, −w]: :func:`calendar_departure`
    inverts this for a click. Unknown departures are never counted feasible.
    """

    def __init__(self, evaluated, *, selected=None):
        cells, counts, weeks, ticks = _calendar_frames(evaluated, selected)
        fig = new_figure(title="Feasible departures per day", y_axis_label="Week of",
                         tools=(), toolbar_location=None, x_axis_location="above",
                         height=110 + CALENDAR_ROW_PX * weeks, x_range=Range1d(0, 7),
                         y_range=Range1d(-weeks, 0))
        fig.xgrid.visible = fig.ygrid.visible = False
        _set_ticks(fig.xaxis, {i + 0.5: d for i, d in enumerate(_WEEKDAYS)})
        _set_ticks(fig.yaxis, ticks)
        self._cells = ColumnDataSource(data=columns(cells))
        self._counts = ColumnDataSource(data=columns(counts))
        rects = fig.quad(left="x0", right="x1", bottom="y0", top="y1", source=self._cells,
                         fill_color="colour", line_color="edge", line_width="edge_width")
        fig.text("x", "y", text="count", source=self._counts, text_align="center",
                 text_baseline="middle", text_font_size="8pt", text_color="#222222")
        fig.add_tools(HoverTool(renderers=[rects], tooltips=[("", "@date"), ("", "@text")]))
        self.figure = fig

    def update(self, evaluated, *, selected=None) -> None:
        """Draw other judgements (new limits) or another selected day, same days."""
        cells, counts, _, _ = _calendar_frames(evaluated, selected)
        self._cells.data, self._counts.data = columns(cells), columns(counts)

    def on_tap(self, callback) -> None:
        """Call ``callback(x, y)`` with the data coordinates of a click on the plot."""
        on_tap(self.figure, callback)


def window_calendar(evaluated, *, selected=None):
    """:class:`CalendarPlot`'s figure (a static calendar, e.g. a report)."""
    return CalendarPlot(evaluated, selected=selected).figure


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
