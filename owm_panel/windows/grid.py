"""The seed's Figure 10: per day and hour the bow heave at the site and the transit MSI
maxima against the limits, with the hours of daylight at the site."""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable

import numpy as np
import pandas as pd
import xarray as xr

from .. import __version__
from ..errors import DataFileError, InputError, is_real, show_value
from ..nomenclature import set_attributes
from .criteria import Criteria

__all__ = ["GRID_SYMBOLS", "departure_columns", "departure_hours_of", "departure_span",
           "format_grid",
           "window_grid"]

_NAT = np.datetime64("NaT", "ns")

# --------------------------------------------------------------------------------------------
# Figure 10: the date × hour grid
# --------------------------------------------------------------------------------------------
def _as_utc_datetime64(time) -> np.ndarray:
    if isinstance(time, xr.DataArray):
        time = time.values
    try:
        index = pd.DatetimeIndex(np.atleast_1d(time) if np.ndim(time) == 0 else time)
    except (TypeError, ValueError):
        raise InputError(f"window_grid: time of type {type(time).__name__} cannot be read as "
                         "datetimes; expected hourly UTC time stamps") from None
    if index.tz is not None:
        index = index.tz_convert("UTC").tz_localize(None)
    return index.values.astype("datetime64[ns]")


def _sun_events(dates: np.ndarray, lon: float, lat: float) -> tuple[np.ndarray, ...]:
    """Sunrise and sunset [UTC] of each date (NaT when the sun does not rise or set)."""
    import astral
    import astral.sun

    observer = astral.Observer(latitude=lat, longitude=lon)
    sunrise = np.full(dates.size, _NAT)
    sunset = np.full(dates.size, _NAT)
    for i, day in enumerate(pd.DatetimeIndex(dates).date):  # one call per day, not per state
        for out, event in ((sunrise, astral.sun.sunrise), (sunset, astral.sun.sunset)):
            try:
                when = event(observer, day, tzinfo=dt.UTC)
            except ValueError:  # polar day or night: no such event that day
                continue
            out[i] = np.datetime64(when.replace(tzinfo=None), "ns")
    return sunrise, sunset


def _daylight(times: np.ndarray, lon: float, lat: float, sunrise, sunset) -> np.ndarray:
    """Whether the sun is up at each time, from the sequence of sunrises and sunsets."""
    import astral
    import astral.sun

    events = np.concatenate([sunrise, sunset])
    is_rise = np.concatenate([np.ones(sunrise.size, bool), np.zeros(sunset.size, bool)])
    keep = ~np.isnat(events)
    events, is_rise = events[keep], is_rise[keep]
    order = np.argsort(events, kind="stable")
    events, is_rise = events[order], is_rise[order]
    last = np.searchsorted(events, times, side="right") - 1
    # Before the first event of the period (or with none: polar), ask the sun's elevation.
    decided = last >= 0
    daylight = np.zeros(times.shape, bool)
    daylight[decided] = is_rise[last[decided]]
    if (~decided).any():
        observer = astral.Observer(latitude=lat, longitude=lon)
        for index in zip(*np.nonzero(~decided), strict=True):
            when = pd.Timestamp(times[index]).to_pydatetime().replace(tzinfo=dt.UTC)
            elevation = astral.sun.elevation(observer, when, with_refraction=False)
            daylight[index] = elevation > -0.833  # the zenith 90.833° of sunrise and sunset
    return daylight


def _series(name: str, values, n_time: int) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (n_time,):
        raise InputError(f"window_grid: '{name}' has shape {array.shape}; expected ({n_time},) "
                         "like time")
    bad = np.isinf(array) | (array < 0)
    if name != "bow_heave_site":
        bad |= array > 100
    if bad.any():
        i = int(np.nonzero(bad)[0][0])
        allowed = "≥ 0 [m]" if name == "bow_heave_site" else "in [0, 100] [%]"
        raise InputError(f"window_grid: '{name}'[{i}] = {array[i]}; expected NaN (no data) or "
                         f"a value {allowed}")
    return array


def window_grid(time, *, bow_heave_site, msi_max_out, msi_max_in, site_lon: float,
                site_lat: float, criteria: Criteria | None = None,
                hours: Iterable[int] | None = None) -> xr.Dataset:
    """The seed's Figure 10: per day and hour, bow heave at the site and transit MSI maxima.

    Parameters
    ----------
    time : array-like of datetime64
        Whole hours (UTC), unique, any order.
    bow_heave_site : array-like
        Significant bow heave at the site during that hour; NaN = no data. [m]
    msi_max_out : array-like
        Maximum MSI of a Port→Site transit departing at that hour; NaN = no data. [%]
    msi_max_in : array-like
        Maximum MSI of a Site→Port transit departing at that hour; NaN = no data. [%]
    site_lon, site_lat : float
        Position of the site, for daylight. [°E], [°N]
    criteria : Criteria, optional
        Limits; the seed's Table 2 if omitted.
    hours : iterable of int, optional
        Hours of the day (0–23) to keep as columns; all 24 if omitted.

    Returns
    -------
    xarray.Dataset
        Dims ``date`` (every day from the first to the last of ``time``, midnight UTC) and
        ``hour``: ``bow_heave_site``, ``msi_max_out``, ``msi_max_in`` (NaN where no value was
        given), ``ok_bow_heave_site``, ``ok_msi_max_out``, ``ok_msi_max_in`` (value ≤ limit; NaN →
        False), ``daylight`` (the sun's upper limb is above the horizon, with refraction, at the
        hour's time stamp); on ``date``: ``sunrise``, ``sunset`` (UTC, NaT when there is none).

    Notes
    -----
    Sunrise and sunset are those of the NOAA solar equations (solar zenith 90.833°) [2]_, from
    the ``astral`` package; daylight at an instant is "the last event before it was a sunrise".
    """
    criteria = Criteria() if criteria is None else criteria
    if not isinstance(criteria, Criteria):
        raise InputError(f"window_grid: criteria is a {type(criteria).__name__}; "
                         "expected owm_panel.windows.Criteria")
    for name, value, low, high in (("site_lon", site_lon, -180.0, 360.0),
                                   ("site_lat", site_lat, -90.0, 90.0)):
        if not (is_real(value) and low <= value <= high):
            raise InputError(f"window_grid: {name} = {show_value(value)}; expected a number in "
                             f"[{low:g}, {high:g}] [°]")
    times = _as_utc_datetime64(time)
    if times.size == 0:
        raise InputError("window_grid: time is empty; expected hourly time stamps")
    if np.isnat(times).any():
        i = int(np.nonzero(np.isnat(times))[0][0])
        raise InputError(f"window_grid: time[{i}] is NaT; expected hourly time stamps")
    whole = times.astype("datetime64[h]")
    if (whole != times).any():
        i = int(np.nonzero(whole != times)[0][0])
        raise InputError(f"window_grid: time[{i}] = {times[i]} is not on a whole hour; "
                         "expected hourly time stamps")
    unique, counts = np.unique(whole, return_counts=True)
    if (counts > 1).any():
        raise InputError(f"window_grid: time {unique[counts > 1][0]} appears "
                         f"{counts[counts > 1][0]} times; expected unique hours")
    if hours is None:
        columns = np.arange(24)
    else:
        wanted = list(hours)
        columns = np.unique(np.asarray(wanted))
        if (columns.size == 0 or not np.issubdtype(columns.dtype, np.integer)
                or columns.min() < 0 or columns.max() > 23):
            raise InputError(f"window_grid: hours = {wanted!r}; expected integers in 0–23")
    series = {name: _series(name, values, times.size) for name, values in
              (("bow_heave_site", bow_heave_site), ("msi_max_out", msi_max_out),
               ("msi_max_in", msi_max_in))}

    day = whole.astype("datetime64[D]")
    dates = np.arange(day.min(), day.max() + np.timedelta64(1, "D"))
    row = (day - dates[0]).astype(np.int64)
    hour = (whole - day.astype("datetime64[h]")).astype(np.int64)
    vec = ("date", "hour")
    data = {}
    for name, values in series.items():
        grid = np.full((dates.size, 24), np.nan)
        grid[row, hour] = values
        data[name] = (vec, grid[:, columns])
    limits = dict(zip(("bow_heave_site", "msi_max_out", "msi_max_in"),
                      (criteria.bow_heave_limit, criteria.msi_sail_out_limit,
                       criteria.msi_sail_in_limit), strict=True))
    for name, limit in limits.items():
        data[f"ok_{name}"] = (vec, data[name][1] <= limit)  # NaN compares False: not ok

    dates_ns = dates.astype("datetime64[ns]")
    # Neighbouring days too: far from Greenwich a day's light can start on the previous UTC day.
    around = np.concatenate([dates_ns[:1] - np.timedelta64(1, "D"), dates_ns,
                             dates_ns[-1:] + np.timedelta64(1, "D")])
    sunrise, sunset = _sun_events(around, float(site_lon), float(site_lat))
    cell_time = dates_ns[:, None] + (columns * 3600 * 10**9).astype("timedelta64[ns]")[None, :]
    data["daylight"] = (vec, _daylight(cell_time, float(site_lon), float(site_lat),
                                       sunrise, sunset))
    data["sunrise"] = (("date",), sunrise[1:-1])
    data["sunset"] = (("date",), sunset[1:-1])
    attrs = {"owm_panel_schema": "windows/1", "owm_panel_version": __version__,
             "site_lon": float(site_lon), "site_lat": float(site_lat), **criteria.to_attrs()}
    grid = xr.Dataset(data, coords={"date": dates_ns, "hour": columns}, attrs=attrs)
    return set_attributes(grid)


#: Characters of :func:`format_grid`: (ok, exceeded, no data) by day and by night.
GRID_SYMBOLS = {"day": ("+", "X", "?"), "night": (".", "x", "?")}
_BLOCKS = (("bow_heave_site", "Bow heave at the site [m]", "bow_heave_limit", "m"),
           ("msi_max_out", "Max MSI Port→Site [%]", "msi_sail_out_limit", "%"),
           ("msi_max_in", "Max MSI Site→Port [%]", "msi_sail_in_limit", "%"))


def format_grid(grid: xr.Dataset) -> str:
    """The window grid as text: days as rows, hours as columns, one character per cell.

    Parameters
    ----------
    grid : xarray.Dataset
        Output of :func:`window_grid`.

    Returns
    -------
    str
        Three blocks (bow heave at the site, MSI out, MSI in), each titled with its limit, a
        two-line hour header (tens over units, UTC) and one row per day, then a legend:
        ``+`` ok, ``X`` exceeded, ``?`` no data; at night ``.`` ok, ``x`` exceeded.
    """
    for name in ("bow_heave_site", "msi_max_out", "msi_max_in", "daylight"):
        if name not in grid:
            raise DataFileError(f"format_grid: variable '{name}' is missing; expected the "
                                "output of window_grid")
    hours = grid["hour"].values
    dates = pd.DatetimeIndex(grid["date"].values).strftime("%Y-%m-%d")
    daylight = grid["daylight"].values.astype(bool)
    pad = " " * 11
    header = [pad + "".join(str(h // 10) for h in hours), pad + "".join(str(h % 10) for h in hours)]
    lines = []
    for name, title, limit_name, unit in _BLOCKS:
        limit = float(grid.attrs[limit_name])
        values = grid[name].values
        state = np.where(np.isnan(values), 2, np.where(values <= limit, 0, 1))
        day = np.array(GRID_SYMBOLS["day"])[state]
        night = np.array(GRID_SYMBOLS["night"])[state]
        cells = np.where(daylight, day, night)
        shown = f"{limit:.2f}" if unit == "m" else f"{limit:g}"
        lines.append(f"{title}, limit {shown} {unit}")
        lines.extend(header)
        lines.extend(f"{d} {''.join(row)}" for d, row in zip(dates, cells, strict=True))
        lines.append("")
    lines.append("Legend: + ok, X exceeded, ? no data (day); . ok, x exceeded, ? no data "
                 "(night). Hours UTC.")
    return "\n".join(lines)


def farm_grid(grid: xr.Dataset) -> xr.Dataset:
    """Farm-wide window grid: per (date, hour), how many turbines are workable.

    Parameters
    ----------
    grid : xarray.Dataset
        A farm's :func:`window_grid` results, with a ``site`` dimension.

    Returns
    -------
    xarray.Dataset
        On (date, hour): ``n_workable`` — sites where a departure at that hour meets all three
        criteria at that turbine (MSI Port→Site and Site→Port on its own route, bow heave at
        it), ``n_unknown`` — sites with no data there; on ``site``: ``workable_share``, the
        share of the site's cells with data that are workable; attribute ``n_sites``.
    """
    if "site" not in grid.dims:
        raise InputError("farm_grid: the grid has no 'site' dimension; expected a farm's")
    ok = (grid["ok_bow_heave_site"].astype(bool) & grid["ok_msi_max_out"].astype(bool)
          & grid["ok_msi_max_in"].astype(bool))
    unknown = (grid["bow_heave_site"].isnull() | grid["msi_max_out"].isnull()
               | grid["msi_max_in"].isnull())
    known = (~unknown).sum(("date", "hour"))
    out = xr.Dataset({
        "n_workable": ok.sum("site"), "n_unknown": unknown.sum("site"),
        "workable_share": (ok & ~unknown).sum(("date", "hour")) / known.where(known > 0),
        "daylight": grid["daylight"].astype(bool).any("site") if "site" in grid[
            "daylight"].dims else grid["daylight"].astype(bool),
    }, attrs={"n_sites": int(grid.sizes["site"]),
              "definition": "a turbine counts where a departure at that hour meets all three "
                            "criteria on its own route and at it"})
    return out


def format_farm_grid(grid: xr.Dataset) -> str:
    """A farm's window grid as text (:func:`farm_grid`): one character per cell, ``#`` every
    turbine workable, ``+`` some, ``X`` none (by night ``=``, ``.``, ``x``), ``?`` no data at
    any turbine; then the share of workable cells per site."""
    farm = farm_grid(grid)
    n = farm.attrs["n_sites"]
    work, unknown = farm["n_workable"].values, farm["n_unknown"].values
    state = np.where(unknown == n, 3, np.where(work == n, 0, np.where(work > 0, 1, 2)))
    day = np.array(["#", "+", "X", "?"])[state]
    night = np.array(["=", ".", "x", "?"])[state]
    cells = np.where(farm["daylight"].values, day, night)
    hours = farm["hour"].values
    dates = pd.DatetimeIndex(farm["date"].values).strftime("%Y-%m-%d")
    pad = " " * 11
    lines = [f"Farm of {n} sites: turbines workable per departure hour (MSI out and in, bow "
             "heave at the turbine)",
             pad + "".join(str(h // 10) for h in hours),
             pad + "".join(str(h % 10) for h in hours)]
    lines += [f"{d} {''.join(row)}" for d, row in zip(dates, cells, strict=True)]
    lines += ["", "Legend: # all turbines, + some, X none, ? no data (day); = all, . some, "
                  "x none (night). Hours UTC.", "",
              "Share of workable cells per site [%]:"]
    share = farm["workable_share"].to_series().mul(100).round(1)
    lines += [f"  {name:10s} {v:5.1f}" for name, v in share.items()]
    return "\n".join(lines)


def departure_columns(grid, hours):
    """The columns of a window grid at the hours trips depart.

    A grid's columns are the working day's hours (``schedule.working_hours``); trips leave only
    at ``schedule.departure_hours``, so a green cell at another hour is no window a planner can
    use. Hours that are not whole or not columns of the grid are left out; when none is left
    (departures outside the working day) the grid is returned whole.

    Parameters
    ----------
    grid : xarray.Dataset or None
        A window grid (:func:`window_grid`).
    hours : sequence of float [h UTC]
        The departure hours.
    """
    if grid is None:
        return None
    wanted = {int(h) for h in hours if float(h) == int(h)}
    keep = [int(h) for h in grid["hour"].values if int(h) in wanted]
    if not keep or len(keep) == grid.sizes["hour"]:
        return grid
    return grid.sel(hour=keep)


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


def departure_hours_of(trips: xr.Dataset) -> list[int]:
    """The whole hours [h UTC] at which the trips of results depart (their ``departure``)."""
    departures = pd.DatetimeIndex(np.ravel(trips["departure"].values))
    return sorted({int(h) for h in departures.dropna().hour})


def departure_span(hours) -> str:
    """Departure hours in words for a grid's legend: ``"06:00–12:00"``, or the hours listed
    when they are not every hour of a span (``"06:00, 09:00, 12:00"``)."""
    hours = sorted(int(h) for h in hours)
    if not hours:
        return ""
    if hours == list(range(hours[0], hours[-1] + 1)):
        return f"{hours[0]:02d}:00–{hours[-1]:02d}:00"
    return ", ".join(f"{h:02d}:00" for h in hours)
