"""The site's local time, for display beside UTC.

Every time inside the package is UTC (the metocean files', the departures', the results'); the
local time of the site is only shown beside it, to the planner. The site's time zone is an IANA
name (``Europe/Copenhagen``), read by the standard library's :mod:`zoneinfo` (the tz database of
the system or of the ``tzdata`` package), so summer time changes on the right day. It is the
scenario's ``schedule.time_zone`` when given, else the zone of the port's position (the first
point of ``route.out``; a port is on land or at the coast) from the ``tzfpy`` package, whose
zone boundaries ship inside its wheel (no download, offline).
"""

from __future__ import annotations

import datetime as dt
from functools import lru_cache
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

import numpy as np
import pandas as pd

__all__ = ["local_clock", "local_clocks", "local_span", "time_zone", "zone_at", "zone_info",
           "zone_note"]


def zone_info(name: str) -> ZoneInfo:
    """The :class:`zoneinfo.ZoneInfo` of an IANA name; ``ValueError`` naming the value if it
    is not one (the caller names the key)."""
    try:
        return ZoneInfo(str(name))
    except (ZoneInfoNotFoundError, ValueError, TypeError):
        raise ValueError(f"{name!r} is not an IANA time-zone name") from None


@lru_cache(maxsize=256)  # the same port asked on every selection
def zone_at(lon: float, lat: float) -> str:
    """The IANA time zone at (``lon`` °E, ``lat`` °N): that of the land around, ``Etc/GMT±n``
    (the nautical zone) out at sea, "UTC" for a position the tables do not cover."""
    import tzfpy

    name = tzfpy.get_tz(float(lon), float(lat)) or "UTC"
    try:
        zone_info(name)
    except ValueError:  # a zone newer than the installed tz database
        return "UTC"
    return name


def time_zone(scenario) -> tuple[str, str]:
    """``(name, how)``: the scenario's time zone and where it comes from ("chosen" for
    ``schedule.time_zone``, "inferred from the port's position" otherwise)."""
    if getattr(scenario, "time_zone", None):
        return str(scenario.time_zone), "chosen"
    if scenario.route_out:
        lon, lat = scenario.route_out[0][:2]
        return zone_at(lon, lat), "inferred from the port's position"
    return "UTC", "no port position"


def _local(ts, zone: str) -> pd.Timestamp:
    t = pd.Timestamp(ts)
    t = t.tz_localize("UTC") if t.tzinfo is None else t.tz_convert("UTC")
    return t.tz_convert(zone_info(zone))


def local_clock(ts, zone: str, *, day: bool = False) -> str:
    """The local time of the UTC instant ``ts`` in ``zone``, e.g. "07:00 CET" (with
    ``day``, "Sun 18 Nov 07:00 CET"); the zone's abbreviation, or its offset ("UTC+4") where
    the tz database has none."""
    t = _local(ts, zone)
    return f"{t:%a %d %b }" * day + f"{t:%H:%M} {_abbreviation(t)}"


def local_clocks(times, zone: str) -> np.ndarray:
    """:func:`local_clock` of many UTC instants at once (e.g. a window grid's cells): an array
    of "07:00 CET" strings."""
    local = pd.DatetimeIndex(times).tz_localize("UTC").tz_convert(zone_info(zone))
    names = np.asarray(local.strftime("%Z"), dtype=object)
    for name in {n for n in names if not n or n[0] in "+-"}:  # no abbreviation: the offset
        names[names == name] = _offset(local[np.flatnonzero(names == name)[0]])
    return np.char.add(np.asarray(local.strftime("%H:%M "), dtype=str), names.astype(str))


def local_span(first, last, zone: str) -> str:
    """A run of departures ``first``–``last`` (UTC instants) in local time, e.g.
    "07:00–09:00 CET" (one abbreviation when both share it)."""
    a, b = _local(first, zone), _local(last, zone)
    if pd.Timestamp(first) == pd.Timestamp(last):
        return f"{a:%H:%M} {_abbreviation(a)}"
    if _abbreviation(a) == _abbreviation(b):
        return f"{a:%H:%M}–{b:%H:%M} {_abbreviation(a)}"
    return f"{a:%H:%M} {_abbreviation(a)}–{b:%H:%M} {_abbreviation(b)}"


def _abbreviation(t: pd.Timestamp) -> str:
    name = t.tzname() or ""
    return name if name and name[0] not in "+-" else _offset(t)


def zone_note(scenario) -> str:
    """One line for the command line's output: times are UTC, and the site's local time,
    e.g. "Times are UTC; local time at the site: Europe/Copenhagen (inferred from the port's
    position), CET = UTC+1 on the first and the last day"."""
    name, how = time_zone(scenario)
    if name == "UTC":
        return f"Times are UTC (the site's time zone: UTC, {how})"
    first, last = (_local(pd.Timestamp(d) + pd.Timedelta(hours=12), name)
                   for d in (scenario.start, scenario.end))
    clock = [f"{_abbreviation(t)} = {_offset(t)}" for t in (first, last)]
    when = (f"{clock[0]} on the first and the last day" if clock[0] == clock[1] else
            f"{clock[0]} on the first day, {clock[1]} on the last")
    return f"Times are UTC; local time at the site: {name} ({how}), {when}"


def _offset(t: pd.Timestamp) -> str:
    minutes = int((t.utcoffset() or dt.timedelta(0)).total_seconds() // 60)
    sign, minutes = ("+" if minutes >= 0 else "−"), abs(minutes)
    return f"UTC{sign}{minutes // 60}" + (f":{minutes % 60:02d}" if minutes % 60 else "")
