"""Words and tables for people: why a trip is not feasible (:func:`explain`), the daily
summary (:func:`daily_table`) and the notes on the data behind a run (:func:`data_notes`)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from .. import comfort, trips
from ..errors import DataFileError, InputError

__all__ = ["daily_table", "data_notes", "explain", "phase_words", "unknown_words"]

#: Variables whose NaN explains an unknown state (checked in that order by :func:`explain`).
_STATE_INPUTS = ("hs_sea", "tp_sea", "dir_sea", "hs_swell", "tp_swell", "dir_swell",
                 "wind_speed", "wind_dir", "water_level", "current_speed", "current_dir",
                 "depth", "speed_through_water", "course")
#: Metocean inputs that a partition with hs == 0 does not need.
_PARTITION_OF = {"tp_sea": "hs_sea", "dir_sea": "hs_sea", "tp_swell": "hs_swell",
                 "dir_swell": "hs_swell"}


# --------------------------------------------------------------------------------------------
# Words for the "why" panel
# --------------------------------------------------------------------------------------------
def _number_pair(value: float, limit: float, decimals: int) -> tuple[str, str]:
    # Add decimals until a value above its limit does not print as equal to it.
    while decimals < 6 and value != limit and round(value, decimals) == round(limit, decimals):
        decimals += 1
    return f"{value:.{decimals}f}", f"{limit:.{decimals}f}"



def phase_words(counts):
    """``"by phase: sail-out 12, sail-in 3"`` from state counts per phase code (dict)."""
    names = {code: name for name, code in trips.PHASES.items()}
    return "by phase: " + ", ".join(f"{names[p]} {n}" for p, n in sorted(counts.items()) if n)

def _place(lon: float, lat: float) -> str:
    return (f"{abs(lat):.2f}° {'N' if lat >= 0 else 'S'}, "
            f"{abs(lon):.2f}° {'E' if lon >= 0 else 'W'}")


def _clock(time: np.datetime64, departure: np.datetime64) -> str:
    stamp = np.datetime_as_string(np.datetime64(time, "m"), unit="m")
    same_day = np.datetime64(time, "D") == np.datetime64(departure, "D")
    return stamp[11:16] if same_day else stamp.replace("T", " ")


def _trip_position(evaluated: xr.Dataset, trip) -> int:
    n_trip = evaluated.sizes["trip"]
    if isinstance(trip, int | np.integer) and not isinstance(trip, bool):
        if not -n_trip <= trip < n_trip:
            raise InputError(f"explain: trip = {trip}; expected a position in "
                             f"[0, {n_trip - 1}] or a departure time")
        return int(trip) % n_trip
    try:
        stamp = pd.Timestamp(trip)
        if stamp.tz is not None:
            stamp = stamp.tz_convert("UTC").tz_localize(None)
        wanted = np.datetime64(stamp, "ns")
    except (ValueError, TypeError):
        raise InputError(f"explain: trip = {trip!r}; expected a position or a departure "
                         "time") from None
    hits = np.nonzero(evaluated["departure"].values == wanted)[0]
    if hits.size == 0:
        raise InputError(f"explain: no trip departs at {wanted}; expected one of the "
                         f"{n_trip} departures")
    return int(hits[0])


def _missing_inputs(evaluated: xr.Dataset, position: int, time: np.datetime64,
                    phase: str) -> list[str]:
    if "time" not in evaluated or "step" not in evaluated["time"].dims:
        return []
    one = evaluated.isel(trip=position)
    steps = np.nonzero(one["time"].values == time)[0]
    if steps.size == 0:
        return []
    state = one.isel(step=int(steps[0]))
    missing = []
    for name in _STATE_INPUTS:
        if name not in state or not np.isnan(float(state[name])):
            continue
        partition = _PARTITION_OF.get(name)
        if partition in state and float(state[partition]) == 0.0:
            continue  # a calm partition needs no period or direction
        missing.append(name)
    criterion = "bow_heave" if phase == "operation" else "msi"
    if not missing and criterion in state and np.isnan(float(state[criterion])):
        missing.append(criterion)  # no input to blame: say at least which output is missing
    return missing


def unknown_words(evaluated: xr.Dataset, position: int) -> str:
    """Where and why the trip at ``position`` is unknown, e.g. ``no data in the sail-out at
    06:20 (55.45° N, 8.30° E): tp_swell is NaN``."""
    one = evaluated.isel(trip=position)
    departure = one["departure"].values
    phase = str(one["unknown_phase"].values)
    time = one["unknown_time"].values
    if np.isnat(time):
        return f"the trip has no {phase} step"
    words = (f"no data in the {phase} at {_clock(time, departure)} "
             f"({_place(float(one['unknown_lon']), float(one['unknown_lat']))})")
    missing = _missing_inputs(evaluated, position, time, phase)
    if missing:
        words += f": {', '.join(missing)} {'is' if len(missing) == 1 else 'are'} NaN"
    return words


def _extrapolated_words(one) -> str:
    """`` (MSI extrapolated: …)`` when the failing step's mean encounter frequency lies outside
    the O'Hanlon & McCauley fit (``msi_out_of_range``), else ``""`` (step variables needed)."""
    if not {"msi_out_of_range", "frequency_msi", "time"} <= set(one.variables):
        return ""
    at = np.flatnonzero(one["time"].values == one["failure_time"].values)
    if at.size == 0 or not bool(one["msi_out_of_range"].values[at[0]]):
        return ""
    f = float(one["frequency_msi"].values[at[0]])
    lo, hi = comfort.MSI_FIT_RANGE_HZ
    return (f" (MSI extrapolated: mean encounter frequency {f:.3f} Hz, outside the fit's "
            f"{lo:g}–{hi:g} Hz)")


def explain(evaluated: xr.Dataset, trip) -> str:
    """Say in plain words why a trip is feasible, not feasible or unknown.

    Parameters
    ----------
    evaluated : xarray.Dataset
        Output of :func:`evaluate_trips` (or :func:`apply_criteria`; then the missing inputs of
        an unknown state cannot be named).
    trip : int or datetime-like
        Position of the trip along ``trip`` (0-based, not a coordinate label) or its departure
        time (UTC if naive).

    Returns
    -------
    str
        One line, e.g. ``"sail-out MSI 31 % at 07:40 (55.52° N, 8.21° E) exceeds 25 %"`` or
        ``"feasible: max sail-out MSI 12 % ≤ 25 %, max bow heave 0.41 m ≤ 0.60 m, max sail-in
        MSI 20 % ≤ 50 %"``. Times are UTC (HH:MM on the departure day, else the date too).
    """
    for name in ("feasible", "unknown", "failure", "msi_max_sail_out"):
        if name not in evaluated:
            raise DataFileError(f"explain: variable '{name}' is missing; expected the output "
                                "of evaluate_trips")
    position = _trip_position(evaluated, trip)
    one = evaluated.isel(trip=position)
    attrs = evaluated.attrs
    out_limit = float(attrs["msi_sail_out_limit"])
    heave_limit = float(attrs["bow_heave_limit"])
    in_limit = float(attrs["msi_sail_in_limit"])
    require_in = bool(attrs["require_sail_in"])
    departure = one["departure"].values
    units = {"sail-out MSI": ("%", out_limit, 0), "operation bow heave": ("m", heave_limit, 2),
             "sail-in MSI": ("%", in_limit, 0)}

    parts = []
    failure = str(one["failure"].values)
    if failure:
        unit, limit, decimals = units[failure]
        value, shown_limit = _number_pair(float(one["failure_value"]), limit, decimals)
        parts.append(f"{failure} {value} {unit} at {_clock(one['failure_time'].values, departure)}"
                     f" ({_place(float(one['failure_lon']), float(one['failure_lat']))}) "
                     f"exceeds {shown_limit} {unit}")
        if failure.endswith("MSI"):
            parts[-1] += _extrapolated_words(one)
    if bool(one["unknown"]):
        words = unknown_words(evaluated, position)
        parts.append(("also " if failure else "unknown: ") + words + " (not judged feasible)")
    if parts:
        return "; ".join(parts)

    def judged(label, name, unit, limit, decimals):
        value = float(one[name])
        if np.isnan(value):
            return f"{label} unknown"
        shown, shown_limit = _number_pair(value, limit, decimals)
        sign = "≤" if value <= limit else ">"
        return f"max {label} {shown} {unit} {sign} {shown_limit} {unit}"

    text = ("feasible: " + judged("sail-out MSI", "msi_max_sail_out", "%", out_limit, 0) + ", "
            + judged("bow heave", "bow_heave_max_operation", "m", heave_limit, 2))
    sail_in = judged("sail-in MSI", "msi_max_sail_in", "%", in_limit, 0)
    if require_in:
        return text + ", " + sail_in
    return text + f"; sail-in not required ({sail_in})"


# --------------------------------------------------------------------------------------------
# Summaries
# --------------------------------------------------------------------------------------------
def daily_table(evaluated: xr.Dataset) -> pd.DataFrame:
    """Per day the departures, how many are feasible, not feasible or unknown, and which.

    Parameters
    ----------
    evaluated : xarray.Dataset
        Output of :func:`evaluate_trips` or :func:`apply_criteria`.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``date`` (UTC day of departure), columns ``departures``, ``feasible``,
        ``not_feasible`` (judged and failed), ``unknown`` (counted apart, never feasible) and
        ``feasible_departures`` (space-separated HH:MM UTC, ``""`` if none).

        With a ``member`` dim (ensembles) ``feasible``, ``not_feasible`` and ``unknown`` count
        member trips (they add up to ``departures × members``, column ``members``) and
        ``feasible_departures`` lists the departures feasible in every member.
    """
    for name in ("departure", "feasible", "unknown"):
        if name not in evaluated:
            raise DataFileError(f"daily_table: variable '{name}' is missing; expected the output "
                                "of evaluate_trips")
    departure = pd.DatetimeIndex(evaluated["departure"].values)
    members = evaluated.sizes.get("member", 0)
    flags = {name: evaluated[name].transpose(..., "trip").values.astype(bool).reshape(
        -1, departure.size) for name in ("feasible", "unknown")}  # (members or 1, trip)
    feasible, unknown = flags["feasible"], flags["unknown"]
    frame = pd.DataFrame({"date": departure.normalize(), "feasible": feasible.sum(axis=0),
                          "unknown": unknown.sum(axis=0),
                          "not_feasible": (~feasible & ~unknown).sum(axis=0),
                          "always": feasible.all(axis=0),
                          "clock": departure.strftime("%H:%M")})
    grouped = frame.groupby("date", sort=True)
    table = pd.DataFrame({
        "departures": grouped.size(),
        "feasible": grouped["feasible"].sum(),
        "not_feasible": grouped["not_feasible"].sum(),
        "unknown": grouped["unknown"].sum(),
    }).astype(int)
    if members:
        table.insert(1, "members", members)
    hours = frame[frame["always"]].sort_values("clock").groupby("date")["clock"].agg(" ".join)
    table["feasible_departures"] = hours.reindex(table.index, fill_value="")
    return table


def data_notes(evaluated: xr.Dataset, *, rao: xr.Dataset | None = None) -> list[str]:
    """Warnings about states that were not judged as usual: unknown trips and clamped states.

    Parameters
    ----------
    evaluated : xarray.Dataset
        Output of :func:`evaluate_trips` (a ``member`` dim is counted over).
    rao : xarray.Dataset, optional
        The RAO database of the run, to say which of depth and speed left its table.

    Returns
    -------
    list of str
        One line per kind, none when everything was judged from data inside the RAO table:

        - ``"3 of 14 trips unknown (no data; never counted feasible), first 2018-11-19 06:00:
          no data in the sail-out at 06:21 (55.45° N, 8.31° E): hs_sea, … are NaN"``;
        - ``"6987 of 18725 states at sea (37 %) lie outside the RAO table (depth 2.97–4.99 m,
          table 5.00–35.00 m: 2139 states; …) and were clamped to its edge (rao_clamped)"``.

    Notes
    -----
    Clamped states are computed with the RAO at the table's edge (docs/missing_data.md): they
    are judged, not unknown, but the planner should know how many there were.
    """
    notes = []
    unknown = np.asarray(evaluated["unknown"].values, dtype=bool)
    if unknown.any():
        flat = np.argwhere(unknown)[0]
        one = evaluated.isel(member=int(flat[0])) if unknown.ndim == 2 else evaluated
        position = int(flat[-1])
        departure = one["departure"].values[position]
        stamp = np.datetime_as_string(np.datetime64(departure, "m"), unit="m").replace("T", " ")
        kind = "member trips" if unknown.ndim == 2 else "trips"
        why = f": {unknown_words(one, position)}" if "unknown_phase" in one else ""
        notes.append(f"{int(unknown.sum())} of {unknown.size} {kind} unknown (no data; never "
                     f"counted feasible), first {stamp}{why}")
    if "depth_limited" in evaluated and "phase" in evaluated:
        notes += depth_limited_notes(evaluated)
    if "rao_clamped" in evaluated and "phase" in evaluated:
        at_sea = (evaluated["phase"] >= 0).values
        clamped = np.asarray(evaluated["rao_clamped"].values, dtype=bool)
        at_sea = np.broadcast_to(at_sea, clamped.shape)
        hit = clamped & at_sea
        if hit.any():
            causes = []
            if rao is not None:
                for name, variable, coord, unit in (
                        ("depth", "depth", "depth", "m"),
                        ("speed through the water", "speed_through_water", "speed", "m/s")):
                    value = np.asarray(evaluated[variable].values, dtype=float)
                    lo, hi = float(rao[coord].min()), float(rao[coord].max())
                    out = hit & ((value < lo) | (value > hi))
                    if out.any():
                        seen = value[out]
                        causes.append(f"{name} {seen.min():.2f}–{seen.max():.2f} {unit}, table "
                                      f"{lo:.2f}–{hi:.2f} {unit}: {int(out.sum())} states")
            phase = np.broadcast_to(evaluated["phase"].values, clamped.shape)
            causes.append(phase_words({p: int(np.count_nonzero(hit & (phase == p)))
                                       for p in (0, 1, 2)}))
            share = 100.0 * hit.sum() / max(int(at_sea.sum()), 1)
            why = f" ({'; '.join(causes)})" if causes else ""
            notes.append(f"{int(hit.sum())} of {int(at_sea.sum())} states at sea ({share:.0f} %) "
                         f"lie outside the RAO table{why} and were clamped to its edge "
                         "(rao_clamped)")
    return notes


def depth_limited_notes(evaluated: xr.Dataset) -> list[str]:
    """The warning about states whose Hs was limited by depth (one line, or none):
    ``"412 of 95312 states at sea had Hs limited by the depth, Hs ≤ 0.78·h (waves of the data in
    shallower water; depth_limited): sail-out 300, operation 0, sail-in 112; first at
    52.9710° N, 0.8460° E, depth 2.1 m"``."""
    phase = np.asarray(evaluated["phase"].values)
    hit = np.asarray(evaluated["depth_limited"].values, dtype=bool)
    phase = np.broadcast_to(phase, hit.shape)
    hit = hit & (phase >= 0)
    if not hit.any():
        return []
    k = np.unravel_index(int(np.argmax(hit)), hit.shape)
    first = None
    if {"lon", "lat", "depth"} <= set(evaluated.variables):
        first = tuple(float(np.broadcast_to(evaluated[v].values, hit.shape)[k])
                      for v in ("lat", "lon", "depth"))
    return [depth_limited_line(int(hit.sum()), int((phase >= 0).sum()),
                               {code: int((hit & (phase == code)).sum()) for code in (0, 1, 2)},
                               first)]


def depth_limited_line(limited: int, at_sea: int, by_phase: dict, first=None) -> str:
    """The words of :func:`depth_limited_notes` from its counts: states limited, states at
    sea, limited states per phase code (0, 1, 2) and the first one's (lat, lon, depth)."""
    counts = ", ".join(f"{name} {int(by_phase.get(code, 0))}"
                       for code, name in ((0, "sail-out"), (1, "operation"), (2, "sail-in")))
    where = ("" if first is None else
             f"; first at {first[0]:.4f}° N, {first[1]:.4f}° E, depth {first[2]:.1f} m")
    return (f"{limited} of {at_sea} states at sea had Hs limited by the depth, Hs ≤ 0.78·h "
            f"(waves of the data in shallower water; depth_limited): {counts}{where}")
