"""The plan in the planner's words: a refused plan (what the page shows next to the widget
that caused it and over the results, from the scenario itself, not from the TOML-keyed message
of :meth:`owm_panel.scenario.Scenario.validate`), the go/no-go of each day, the selected trip's
title and its broken criteria, local time beside UTC."""

from __future__ import annotations

import pandas as pd

from ...errors import OwmError
from ...local_time import local_clock, local_span, time_zone
from ...scenario import Scenario


def too_long_at_sea(scenario: Scenario, *, routes=None, cause: str = "work") -> str | None:
    """Why the trips of ``scenario`` would stay out longer than its longest time at sea, e.g.
    "a 6.5 h job makes the trip 9.4 h, over the 9 h at sea (sail-out 1.5 h + work + sail-in
    1.5 h)"; None if they do not (or the route itself is invalid: its own message says why).

    Parameters
    ----------
    routes : (Route, Route), optional
        Sail-out and sail-in to judge instead of the scenario's (a route not yet accepted).
    cause : {"work", "route", "time at sea"}
        The change that made it: the job's length, the route (a drag, a table edit) or the
        longest time at sea.
    """
    try:
        out, back = scenario.routes() if routes is None else routes
    except OwmError:
        return None
    sail_out, sail_in = out.duration / 3600.0, back.duration / 3600.0
    work, limit = float(scenario.operation_hours), float(scenario.max_time_at_sea_hours)
    total = sail_out + sail_in + work
    if total <= limit + 1e-9:
        return None
    what = {"work": f"a {work:g} h job", "route": "this route",
            "time at sea": f"a {work:g} h job"}[cause]
    return (f"{what} makes the trip {total:.1f} h, over the {limit:g} h at sea (sail-out "
            f"{sail_out:.1f} h + {work:g} h work + sail-in {sail_in:.1f} h)")


def site_zone(scenario: Scenario) -> str:
    """The site's time zone (IANA name): the scenario's ``schedule.time_zone``, else the
    port's (:func:`owm_panel.local_time.time_zone`)."""
    return time_zone(scenario)[0]


def local_time_label(ts, tz: str | None) -> str:
    """The local time beside a UTC time, e.g. " (07:00 CET)"; empty without a zone or in
    UTC itself."""
    if not tz or tz == "UTC":
        return ""
    return f" ({local_clock(ts, tz)})"


def trip_title(departure, verdict: dict, zone: str | None) -> str:
    """The selected trip's title, as the page and the report give it: "Trip departing Sun 18
    Nov 2018 06:00 UTC (07:00 CET) — not feasible: sail-out MSI 31 % > 25 % (+6 %); …"
    (every broken criterion with its margin, :func:`failing_criteria`)."""
    failing = "; ".join(verdict.get("failing") or []) or verdict.get("failure", "")
    outcome = ("unknown (no data)" if verdict.get("unknown") else "feasible"
               if verdict.get("feasible") else f"not feasible: {failing}")
    return (f"Trip departing {pd.Timestamp(departure):%a %d %b %Y %H:%M} UTC"
            f"{local_time_label(departure, zone)} — {outcome}")


def day_lines(evaluated, *, zone: str | None = None) -> list[str]:
    """Per day of departure, the go/no-go in one line, e.g. "Mon 19 Nov: go 06:00–10:00, 5 of
    7 departures" (runs of consecutive feasible departures as ranges; "no-go" when none is
    feasible; unknown departures counted apart, never feasible). With ``zone``, the times are
    marked UTC and the site's local times follow, e.g. "go 06:00–10:00 UTC (07:00–11:00
    CET)"; the days are UTC days.

    Parameters
    ----------
    evaluated : xarray.Dataset
        Judged trips (``departure``, ``feasible``, ``unknown`` per trip), one member.
    zone : str, optional
        The site's time zone (IANA name, :func:`site_zone`); None: UTC only, unmarked.
    """
    import numpy as np
    departure = pd.DatetimeIndex(evaluated["departure"].values)
    feasible = evaluated["feasible"].values.astype(bool)
    unknown = evaluated["unknown"].values.astype(bool)
    lines = []
    for day in departure.normalize().unique():
        at = np.nonzero(departure.normalize() == day)[0]
        ok = feasible[at]
        runs, local, start = [], [], None
        for k, flag in enumerate([*ok, False]):  # runs of consecutive feasible departures
            if flag and start is None:
                start = k
            elif not flag and start is not None:
                first, last = departure[at[start]], departure[at[k - 1]]
                runs.append(f"{first:%H:%M}" if start == k - 1 else
                            f"{first:%H:%M}–{last:%H:%M}")
                if zone is not None:
                    local.append(local_span(first, last, zone))
                start = None
        n_unknown = int(unknown[at].sum())
        tail = f", {n_unknown} unknown" if n_unknown else ""
        beside = f" UTC ({', '.join(local)})" if local and zone != "UTC" else (
            " UTC" if local else "")
        verdict = f"go {', '.join(runs)}{beside}" if runs else "no-go"
        lines.append(f"{day:%a %d %b}: {verdict}, {int(ok.sum())} of {at.size} departures"
                     f"{tail}")
    return lines


#: The criteria of a trip, each (phase maximum, limit attribute, words, unit, decimals).
_CRITERIA = (("msi_max_sail_out", "msi_sail_out_limit", "sail-out MSI", "%", 0),
             ("bow_heave_max_operation", "bow_heave_limit", "bow heave at the turbine", "m", 2),
             ("msi_max_sail_in", "msi_sail_in_limit", "sail-in MSI", "%", 0))


def failing_criteria(evaluated, i: int) -> list[str]:
    """Every criterion trip ``i`` breaks, each with its margin, e.g. "sail-in MSI 65 % > 50 %
    (+15 %)"; the sail-in only when it counts (``require_sail_in``). Empty for a feasible
    trip or one whose failing phases have no data (the "why" says so)."""
    a = evaluated.attrs
    out = []
    for name, limit_key, words, unit, decimals in _CRITERIA:
        if name == "msi_max_sail_in" and not bool(a.get("require_sail_in", True)):
            continue
        value, limit = float(evaluated[name].values[i]), float(a[limit_key])
        if value > limit:  # NaN (no data) is never a failure here
            out.append(f"{words} {value:.{decimals}f} {unit} > {limit:.{decimals}f} {unit} "
                       f"(+{value - limit:.{decimals}f} {unit})")
    return out
