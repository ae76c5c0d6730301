"""Weather windows: per-trip criteria and the per-day × per-hour window grid.

The ``windows`` module turns the per-step motions of simulated trips (the ``trips/1`` dataset of
:mod:`owm_panel.trips`, see ``docs/conventions.md``, "Trip results") into go/no-go decisions
with the seed's criteria (Table 2 of [1]_):

========== ============== =====================
Phase      MSI [%]        Δ_bow^sig [m]
========== ============== =====================
sail-out   ≤ 25           –
operation  –              ≤ 0.60 (4 rungs × 0.20)
sail-in    ≤ 50           –
========== ============== =====================

and the seed's Figure 10 product: per day and hour the bow heave at the site, the maximum MSI
of a Port→Site transit and of a Site→Port transit departing that hour, against the same limits,
with the hours of daylight at the site.

Decisions are split in two so that limits can change live (the app's sliders): a trip's
physics is reduced once to its phase maxima and *running-maximum records* by
:func:`phase_maxima`; :func:`apply_criteria` then judges any limits from that summary alone.
The first step at which a limit ``L`` is exceeded is always a record (a step whose value is
above every earlier one of its phase), so the records answer "where and when did it first
fail" for any ``L`` without the step data.

Missing-data policy (issue 9): a step whose state could not be computed (``state_unknown`` or a
NaN motion) makes its phase's maximum NaN and the phase not feasible; if the phase is required
the trip is ``unknown`` and never feasible. A phase without any step counts as unknown too.
A known exceedance is still reported as the trip's ``failure`` when the trip is also unknown.
Padding steps (phase −1, not at sea) are ignored.

References
----------
.. [1] F. Tomaselli, M. Dixen, R. Bolaños Sanchez and O. Tornfeldt Sørensen, "Decision-making
   tool for offshore wind operation and maintenance based on vessel motions," Frontiers in
   Marine Science, vol. 7, 588624, 2021. :doi:`10.3389/fmars.2020.588624`
.. [2] NOAA Global Monitoring Laboratory, "General solar position calculations" (sunrise and
   sunset at a solar zenith of 90.833°), used through the ``astral`` package.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr

from . import __version__, trips
from .errors import DataFileError, InputError
from .nomenclature import set_attributes

__all__ = [
    "FAILURE_NAMES",
    "PHASES",
    "Criteria",
    "apply_criteria",
    "daily_table",
    "data_notes",
    "evaluate_trips",
    "explain",
    "format_grid",
    "phase_maxima",
    "window_grid",
]

#: Phase codes of the ``phase (trip, step)`` variable and their names (conventions.md).
PHASES = {code: name for name, code in trips.PHASES.items() if code >= 0}
#: Name of the criterion of each phase, as reported in ``failure``.
FAILURE_NAMES = ("sail-out MSI", "operation bow heave", "sail-in MSI")
_SUFFIX = ("sail_out", "operation", "sail_in")
_NAT = np.datetime64("NaT", "ns")
_INT64_MAX = np.iinfo(np.int64).max
#: Variables of the trips/1 schema that the evaluation reads.
_TRIP_VARIABLES = ("departure", "time", "phase", "lon", "lat", "msi", "bow_heave", "hs",
                   "state_unknown")
#: Variables whose NaN explains an unknown state (checked in that order by :func:`explain`).
_STATE_INPUTS = ("hs_sea", "tp_sea", "dir_sea", "hs_swell", "tp_swell", "dir_swell",
                 "wind_speed", "wind_dir", "water_level", "current_speed", "current_dir",
                 "depth", "speed_through_water", "course")
#: Metocean inputs that a partition with hs == 0 does not need.
_PARTITION_OF = {"tp_sea": "hs_sea", "dir_sea": "hs_sea", "tp_swell": "hs_swell",
                 "dir_swell": "hs_swell"}


# --------------------------------------------------------------------------------------------
# Criteria
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Criteria:
    """Feasibility limits of a crew transfer trip (the seed's Table 2 by default).

    Parameters
    ----------
    msi_sail_out_limit : float
        Largest acceptable MSI during the transit Port→Site, in (0, 100]. [%]
    rung_spacing : float
        Vertical distance between the rungs of the boat-landing ladder, > 0. [m]
    rungs : int
        Number of rungs the bow may cover, ≥ 2. [-]
    bow_heave_limit_override : float or None
        Explicit bow heave limit, > 0, replacing ``(rungs − 1) × rung_spacing``. [m]
    msi_sail_in_limit : float
        Largest acceptable MSI during the transit Site→Port, in (0, 100]. [%]
    require_sail_in : bool
        Whether the sail-in criterion decides feasibility. The seed's Table 2 applies it; its
        hindcast comparison (eq. 12) does not ("no constraints were applied on the sail-in").

    Notes
    -----
    The bow heave limit is Δ_LIM = (rungs − 1)·spacing [1]_ (physics reference §4): four rungs at
    0.20 m give 0.60 m. It is rounded to 1e-12 m so that 3 × 0.20 is exactly 0.60 and a bow heave
    of 0.60 m is feasible (criteria are inclusive, ``≤``).
    """

    msi_sail_out_limit: float = 25.0
    rung_spacing: float = 0.20
    rungs: int = 4
    bow_heave_limit_override: float | None = None
    msi_sail_in_limit: float = 50.0
    require_sail_in: bool = True

    def __post_init__(self):
        for name in ("msi_sail_out_limit", "msi_sail_in_limit"):
            value = getattr(self, name)
            if not (_is_real(value) and 0.0 < value <= 100.0):
                raise InputError(
                    f"Criteria field '{name}' = {_show(value)}; expected a number in (0, 100] [%]"
                )
        if not (_is_real(self.rung_spacing) and 0.0 < self.rung_spacing < math.inf):
            raise InputError(
                f"Criteria field 'rung_spacing' = {_show(self.rung_spacing)}; "
                "expected a finite number > 0 [m]"
            )
        if not (isinstance(self.rungs, int | np.integer) and not isinstance(self.rungs, bool)
                and self.rungs >= 2):
            raise InputError(
                f"Criteria field 'rungs' = {_show(self.rungs)}; expected an integer ≥ 2"
            )
        override = self.bow_heave_limit_override
        if override is not None and not (_is_real(override) and 0.0 < override < math.inf):
            raise InputError(
                f"Criteria field 'bow_heave_limit_override' = {_show(override)}; "
                "expected None or a finite number > 0 [m]"
            )
        if not isinstance(self.require_sail_in, bool | np.bool_):
            raise InputError(
                f"Criteria field 'require_sail_in' = {_show(self.require_sail_in)}; "
                "expected true or false"
            )

    @property
    def bow_heave_limit(self) -> float:
        """Largest acceptable significant bow heave during the operation. [m]"""
        if self.bow_heave_limit_override is not None:
            return float(self.bow_heave_limit_override)
        return round((self.rungs - 1) * float(self.rung_spacing), 12)

    @property
    def limits(self) -> tuple[float, float, float]:
        """Limits of the sail-out MSI [%], operation bow heave [m] and sail-in MSI [%]."""
        return (float(self.msi_sail_out_limit), self.bow_heave_limit,
                float(self.msi_sail_in_limit))

    @property
    def required(self) -> tuple[bool, bool, bool]:
        """Whether the sail-out, operation and sail-in criteria decide feasibility."""
        return (True, True, bool(self.require_sail_in))

    def to_attrs(self) -> dict:
        """The criteria as NetCDF-safe attributes (booleans as 0/1)."""
        attrs = {
            "msi_sail_out_limit": float(self.msi_sail_out_limit),
            "bow_heave_limit": self.bow_heave_limit,
            "msi_sail_in_limit": float(self.msi_sail_in_limit),
            "require_sail_in": int(bool(self.require_sail_in)),
            "rungs": int(self.rungs),
            "rung_spacing": float(self.rung_spacing),
        }
        if self.bow_heave_limit_override is not None:
            attrs["bow_heave_limit_override"] = float(self.bow_heave_limit_override)
        return attrs


def _show(value) -> str:
    """repr of a user value, numpy scalars as plain Python ones (``101.0``, not ``np.float64``)."""
    return repr(value.item() if isinstance(value, np.generic) else value)


def _is_real(value) -> bool:
    return (isinstance(value, int | float | np.integer | np.floating)
            and not isinstance(value, bool | np.bool_) and not math.isnan(value))


# --------------------------------------------------------------------------------------------
# Per-trip evaluation
# --------------------------------------------------------------------------------------------
def _source(ds: xr.Dataset) -> str:
    source = ds.encoding.get("source")
    return f"'{source}'" if source else "dataset"


def _check_trips(trips: xr.Dataset) -> None:
    where = f"trips {_source(trips)}"
    if not isinstance(trips, xr.Dataset):
        raise DataFileError(f"trips: got {type(trips).__name__}; expected an xarray.Dataset "
                            "with the trips/1 schema")
    for name in _TRIP_VARIABLES:
        if name not in trips.variables:
            raise DataFileError(f"{where}: variable '{name}' is missing; expected the trips/1 "
                                f"schema ({', '.join(_TRIP_VARIABLES)})")
    for name in _TRIP_VARIABLES:
        expected = ("trip",) if name == "departure" else ("trip", "step")
        if set(trips[name].dims) != set(expected):
            raise DataFileError(f"{where}: variable '{name}' has dims {trips[name].dims}; "
                                f"expected {expected}")
    for name in ("departure", "time"):
        if not np.issubdtype(trips[name].dtype, np.datetime64):
            raise DataFileError(f"{where}: variable '{name}' has dtype {trips[name].dtype}; "
                                "expected datetime64")
    phase = trips["phase"].values
    bad = (phase < -1) | (phase > 2) | (phase != np.round(phase))
    if bad.any():
        trip, step = (int(i[0]) for i in np.nonzero(bad))
        raise DataFileError(f"{where}: variable 'phase' is {float(phase[trip, step]):g} at trip "
                            f"{trip}, step {step}; expected -1, 0, 1 or 2")


def phase_maxima(trips: xr.Dataset) -> xr.Dataset:
    """Reduce trips to what any criteria need: phase maxima, unknowns and running-max records.

    Parameters
    ----------
    trips : xarray.Dataset
        Trip results (``trips/1`` schema, dims ``trip`` and ``step``) with at least
        ``departure, time, phase, lon, lat, msi, bow_heave, hs, state_unknown``.

    Returns
    -------
    xarray.Dataset
        On dim ``trip``: ``departure``; ``msi_max_sail_out`` [%], ``bow_heave_max_operation`` [m],
        ``msi_max_sail_in`` [%] (NaN when the phase has an unknown state or no step);
        ``hs_max_sail_out``, ``hs_max_operation`` [m] (NaN if an Hs is NaN);
        per phase ``<p>`` in ``sail_out, operation, sail_in``: ``unknown_<p>`` (bool) and the
        time, lon, lat of its first unknown step ``unknown_time_<p>, unknown_lon_<p>,
        unknown_lat_<p>`` (NaT/NaN if none). On dim ``record``: the running-maximum records of
        every phase's criterion value over its known steps, sorted by phase, trip and time:
        ``record_phase, record_trip, record_value, record_time, record_lon, record_lat``.

    Notes
    -----
    Phase maxima are taken over the steps of that phase only; padding (phase −1) is ignored.
    A step is unknown if ``state_unknown`` is set or its criterion value (MSI in transit, bow
    heave in operation) is NaN. Cost: a few passes over the (trip, step) arrays, vectorised.
    """
    _check_trips(trips)
    trips = trips.transpose("trip", "step", ...)

    def get(name, dtype):
        return np.asarray(trips.variables[name].values, dtype=dtype)  # no copy if it fits

    phase = get("phase", np.int8)
    state_unknown = get("state_unknown", bool)
    time = get("time", "datetime64[ns]")
    lon = get("lon", float)
    lat = get("lat", float)
    msi = get("msi", float)
    hs = get("hs", float)
    values = (msi, get("bow_heave", float), msi)
    n_trip = phase.shape[0]
    rows = np.arange(n_trip)

    data = {"departure": (("trip",), get("departure", "datetime64[ns]"))}
    maxima = {}
    hs_maxima = {}
    records = []
    for code, (suffix, value) in enumerate(zip(_SUFFIX, values, strict=True)):
        # Work on the columns where the phase occurs at all (a third of the steps each).
        columns = np.nonzero((phase == code).any(axis=0))[0]
        lo, hi = (columns[0], columns[-1] + 1) if columns.size else (0, 0)
        in_phase = phase[:, lo:hi] == code
        bad = in_phase & (state_unknown[:, lo:hi] | np.isnan(value[:, lo:hi]))
        good = in_phase & ~bad
        has_bad = bad.any(axis=1)
        unknown = has_bad | ~in_phase.any(axis=1)
        known = np.where(good, value[:, lo:hi], -np.inf)
        running = np.maximum.accumulate(known, axis=1)
        # A record beats every earlier known value of its phase; the first step above any
        # limit is always one, which is what makes apply_criteria independent of the steps.
        is_record = good.copy()
        is_record[:, 1:] &= known[:, 1:] > running[:, :-1]
        # flat indices and a division: the same (trip, step) pairs in the same order, cheaper
        # than the 2-D np.nonzero
        record_trip, record_step = np.divmod(np.flatnonzero(is_record), max(hi - lo, 1))
        records.append((code, record_trip, record_step + lo))
        last = running[:, -1] if hi > lo else np.full(n_trip, np.nan)
        maxima[code] = np.where(unknown, np.nan, last)
        if code < 2:
            # np.max propagates a NaN Hs: no data never becomes a smaller maximum.
            hs_max = np.max(np.where(in_phase, hs[:, lo:hi], -np.inf), axis=1, initial=-np.inf)
            hs_maxima[code] = np.where(in_phase.any(axis=1), hs_max, np.nan)

        first_bad = np.argmax(bad, axis=1) + lo if hi > lo else np.zeros(n_trip, np.intp)
        data[f"unknown_{suffix}"] = (("trip",), unknown)
        data[f"unknown_time_{suffix}"] = (("trip",),
                                          np.where(has_bad, time[rows, first_bad], _NAT))
        data[f"unknown_lon_{suffix}"] = (("trip",),
                                         np.where(has_bad, lon[rows, first_bad], np.nan))
        data[f"unknown_lat_{suffix}"] = (("trip",),
                                         np.where(has_bad, lat[rows, first_bad], np.nan))

    data["msi_max_sail_out"] = (("trip",), maxima[0])
    data["bow_heave_max_operation"] = (("trip",), maxima[1])
    data["msi_max_sail_in"] = (("trip",), maxima[2])
    data["hs_max_sail_out"] = (("trip",), hs_maxima[0])
    data["hs_max_operation"] = (("trip",), hs_maxima[1])

    record_phase = np.concatenate([np.full(r[1].size, r[0], dtype=np.int8) for r in records])
    record_trip = np.concatenate([r[1] for r in records]).astype(np.int64)
    record_step = np.concatenate([r[2] for r in records]).astype(np.int64)
    record_value = np.concatenate([values[r[0]][r[1], r[2]] for r in records])
    data["record_phase"] = (("record",), record_phase)
    data["record_trip"] = (("record",), record_trip)
    data["record_value"] = (("record",), record_value)
    data["record_time"] = (("record",), time[record_trip, record_step])
    data["record_lon"] = (("record",), lon[record_trip, record_step])
    data["record_lat"] = (("record",), lat[record_trip, record_step])

    coords = {"trip": trips["trip"].values} if "trip" in trips.coords else {}
    out = xr.Dataset(data, coords=coords,
                     attrs={"owm_panel_schema": "phase_maxima/1",
                            "owm_panel_version": __version__})
    return set_attributes(out)


def apply_criteria(maxima: xr.Dataset, criteria: Criteria | None = None) -> xr.Dataset:
    r"""Judge trips against ``criteria`` from their :func:`phase_maxima` alone.

    Parameters
    ----------
    maxima : xarray.Dataset
        Output of :func:`phase_maxima`.
    criteria : Criteria, optional
        Limits; the seed's Table 2 (``Criteria()``) if omitted.

    Returns
    -------
    xarray.Dataset
        On dim ``trip``: ``departure``, the phase maxima, flags ``feasible_sail_out,
        feasible_operation, feasible_sail_in, feasible``, ``unknown``; the first failure:
        ``failure`` (``"sail-out MSI"``, ``"operation bow heave"``, ``"sail-in MSI"`` or ``""``),
        ``failure_time``, ``failure_lon`` [°E], ``failure_lat`` [°N], ``failure_value`` [% or m];
        and the first unknown required state: ``unknown_phase`` (``"sail-out"``, ``"operation"``,
        ``"sail-in"`` or ``""``), ``unknown_time``, ``unknown_lon``, ``unknown_lat``. The criteria
        are stored in the attributes.

    Notes
    -----
    A phase is feasible if it has no unknown state and its maximum is ≤ its limit. The trip is
    feasible if every required phase is (the seed's eq. 12 with Table 2's limits [1]_):

    .. math:: \mathrm{MSI}(t) \le \mathrm{MSI}^{LIM}_{out}\ \text{(sail-out)}\ \&\
              \Delta^{sig}_{bow}(t) \le \Delta^{LIM}\ \text{(operation)}\ \&\
              \mathrm{MSI}(t) \le \mathrm{MSI}^{LIM}_{in}\ \text{(sail-in, if required)}

    The first failure is the earliest step of a required phase whose value exceeds its limit,
    found among the running-maximum records in O(number of records).
    """
    criteria = Criteria() if criteria is None else criteria
    if not isinstance(criteria, Criteria):
        raise InputError(f"apply_criteria: criteria is a {type(criteria).__name__}; "
                         "expected owm_panel.windows.Criteria")
    if maxima.attrs.get("owm_panel_schema") != "phase_maxima/1":
        raise DataFileError(f"phase maxima {_source(maxima)}: attribute owm_panel_schema = "
                            f"{maxima.attrs.get('owm_panel_schema')!r}; expected "
                            "'phase_maxima/1' (the output of phase_maxima)")
    limits = np.array(criteria.limits)
    required = np.array(criteria.required)
    n_trip = maxima.sizes["trip"]
    variables = maxima.variables

    def get(name):
        return variables[name].values  # no DataArray construction: this runs per slider move

    # --- first exceedance per (phase, trip): the first record above the limit.
    record_phase = get("record_phase").astype(np.intp)
    group = record_phase * n_trip + get("record_trip")
    record_value = get("record_value")
    n_records = np.bincount(group, minlength=3 * n_trip)
    n_within = np.bincount(group, weights=record_value <= limits[record_phase],
                           minlength=3 * n_trip).astype(np.intp)
    start = np.cumsum(n_records) - n_records
    exceeded = (n_within < n_records).reshape(3, n_trip)
    first = np.where(exceeded.ravel(), start + n_within, 0).reshape(3, n_trip)
    if record_value.size == 0:  # nothing known at all: no failure can be indexed
        record_time = np.array([_NAT])
        record_lon = record_lat = record_value = np.array([np.nan])
    else:
        record_time = get("record_time").astype("datetime64[ns]")
        record_lon = get("record_lon")
        record_lat = get("record_lat")
    failing = exceeded & required[:, None]
    fail_key = np.where(failing, record_time[first].view(np.int64), _INT64_MAX)
    which = np.argmin(fail_key, axis=0)
    rows = np.arange(n_trip)
    chosen = first[which, rows]
    any_failure = failing.any(axis=0)

    # --- first unknown state of a required phase (a phase without steps sorts last).
    def stacked(name):
        return np.stack([get(f"{name}_{suffix}") for suffix in _SUFFIX])

    unknown_required = stacked("unknown").astype(bool) & required[:, None]
    unknown_times = stacked("unknown_time").astype("datetime64[ns]")
    unknown_key = np.where(unknown_required,
                           np.where(np.isnat(unknown_times), _INT64_MAX - 1,
                                    unknown_times.view(np.int64)),
                           _INT64_MAX)
    first_unknown = np.argmin(unknown_key, axis=0)
    unknown = unknown_required.any(axis=0)

    maxima_values = [get("msi_max_sail_out"), get("bow_heave_max_operation"),
                     get("msi_max_sail_in")]
    # NaN (unknown) maxima compare False: never feasible.
    feasible_phase = [m <= limit for m, limit in zip(maxima_values, limits, strict=True)]
    feasible = feasible_phase[0] & feasible_phase[1] & (feasible_phase[2]
                                                        | (not criteria.require_sail_in))
    data = {
        "departure": get("departure").astype("datetime64[ns]"),
        "msi_max_sail_out": maxima_values[0],
        "bow_heave_max_operation": maxima_values[1],
        "msi_max_sail_in": maxima_values[2],
        "hs_max_sail_out": get("hs_max_sail_out"),
        "hs_max_operation": get("hs_max_operation"),
        "feasible_sail_out": feasible_phase[0],
        "feasible_operation": feasible_phase[1],
        "feasible_sail_in": feasible_phase[2],
        "feasible": feasible,
        "unknown": unknown,
        "failure": np.where(any_failure, np.array(FAILURE_NAMES)[which], ""),
        "failure_time": np.where(any_failure, record_time[chosen], _NAT),
        "failure_lon": np.where(any_failure, record_lon[chosen], np.nan),
        "failure_lat": np.where(any_failure, record_lat[chosen], np.nan),
        "failure_value": np.where(any_failure, record_value[chosen], np.nan),
        "unknown_phase": np.where(unknown, np.array(list(PHASES.values()))[first_unknown], ""),
        "unknown_time": np.where(unknown, unknown_times[first_unknown, rows], _NAT),
        "unknown_lon": np.where(unknown, stacked("unknown_lon")[first_unknown, rows], np.nan),
        "unknown_lat": np.where(unknown, stacked("unknown_lat")[first_unknown, rows], np.nan),
    }
    # fastpath: every array above already has its final dtype (float, bool, str, datetime64[ns]);
    # skipping xarray's conversions makes a re-evaluation ten times cheaper.
    out = xr.Dataset({name: xr.Variable(("trip",), array, fastpath=True)
                      for name, array in data.items()},
                     coords={"trip": variables["trip"]} if "trip" in maxima.coords else None,
                     attrs={"owm_panel_schema": "trip_evaluation/1",
                            "owm_panel_version": __version__, **criteria.to_attrs()})
    return set_attributes(out)


def evaluate_trips(trips: xr.Dataset, criteria: Criteria | None = None) -> xr.Dataset:
    """Per-trip maxima, feasibility flags and first failure of trip results.

    Parameters
    ----------
    trips : xarray.Dataset
        Trip results (``trips/1`` schema, see :func:`phase_maxima`).
    criteria : Criteria, optional
        Limits; the seed's Table 2 (``Criteria()``) if omitted.

    Returns
    -------
    xarray.Dataset
        ``trips`` with the per-trip variables of :func:`apply_criteria` added on ``trip``
        (conventions.md, "Trip results") and the criteria in its attributes.

    Notes
    -----
    Equal to ``apply_criteria(phase_maxima(trips), criteria)`` merged into ``trips``; keep the
    :func:`phase_maxima` result when the limits change repeatedly.
    """
    evaluated = apply_criteria(phase_maxima(trips), criteria)
    # variables, not DataArrays: they are on the trips' own ``trip`` index, so xarray's
    # alignment (a third of this function's cost) has nothing to do
    out = trips.assign({name: evaluated.variables[name] for name in evaluated.data_vars
                        if name != "departure"})
    out.attrs.update({k: v for k, v in evaluated.attrs.items()
                      if k not in ("owm_panel_schema", "owm_panel_version")})
    return set_attributes(out)


# --------------------------------------------------------------------------------------------
# Words for the "why" panel
# --------------------------------------------------------------------------------------------
def _number_pair(value: float, limit: float, decimals: int) -> tuple[str, str]:
    # Add decimals until a value above its limit does not print as equal to it.
    while decimals < 6 and value != limit and round(value, decimals) == round(limit, decimals):
        decimals += 1
    return f"{value:.{decimals}f}", f"{limit:.{decimals}f}"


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


def _unknown_words(evaluated: xr.Dataset, position: int) -> str:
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
    if bool(one["unknown"]):
        words = _unknown_words(evaluated, position)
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
        why = f": {_unknown_words(one, position)}" if "unknown_phase" in one else ""
        notes.append(f"{int(unknown.sum())} of {unknown.size} {kind} unknown (no data; never "
                     f"counted feasible), first {stamp}{why}")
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
            share = 100.0 * hit.sum() / max(int(at_sea.sum()), 1)
            why = f" ({'; '.join(causes)})" if causes else ""
            notes.append(f"{int(hit.sum())} of {int(at_sea.sum())} states at sea ({share:.0f} %) "
                         f"lie outside the RAO table{why} and were clamped to its edge "
                         "(rao_clamped)")
    return notes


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
        if not (_is_real(value) and low <= value <= high):
            raise InputError(f"window_grid: {name} = {_show(value)}; expected a number in "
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
