"""Trips: vessel agents sail out, work at the site and sail back, all departures at once.

Every departure is an agent (paper §2). With the speed over ground prescribed per leg, an
agent's kinematics depend only on the time since it left, so one timeline (``Timeline``) holds
the position, course, speed and phase of every agent at every step, and the agents differ only
by their start time. All agents are then evaluated together: the metocean state is sampled at
every (departure + τ, position) at once, turned into sea states relative to the vessel and fed
to the engine in one vectorised call.

A later speed-adaptation rule changes only how a timeline is made (each agent then gets its own
rows of τ, position and speed); the evaluation below takes per-agent kinematics already.

Relative quantities per step (physics reference §1, §3):

- speed through the water U = SOG − current·ê_course (vessel velocity over ground minus the
  current velocity, projected on the course);
- relative heading of each partition β = (course − θ_from − 180°) mod 360°;
- depth = still-water depth of the bathymetry + water level at the agent's position.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import xarray as xr

from . import __version__, engine, metocean, spectra
from .constants import KNOT
from .errors import InputError, RouteError
from .nomenclature import set_attributes
from .route import Route

__all__ = [
    "PHASES",
    "SpeedRule",
    "StateMemo",
    "Timeline",
    "evaluate_agents",
    "simulate_adaptive",
    "simulate_trips",
    "trip_timeline",
]

#: Phase codes of the ``phase`` variable.
PHASES = {"sail-out": 0, "operation": 1, "sail-in": 2, "not at sea": -1}

_METOCEAN = (
    "hs_sea", "tp_sea", "dir_sea", "hs_swell", "tp_swell", "dir_swell",
    "wind_speed", "wind_dir", "water_level", "current_speed", "current_dir",
)


@dataclass(frozen=True)
class Timeline:
    """Kinematics of agents at their steps; rows are agents (or one row shared by all).

    Attributes
    ----------
    tau : (n_row, n_step) float
        Time since departure. [s]
    lon, lat, course, speed : (n_row, n_step) float
        Position [°E, °N], course over ground [°], speed over ground [m s⁻¹].
    phase : (n_row, n_step) int8
        :data:`PHASES` code.
    """

    tau: np.ndarray
    lon: np.ndarray
    lat: np.ndarray
    course: np.ndarray
    speed: np.ndarray
    phase: np.ndarray

    @property
    def n_step(self):
        return self.tau.shape[1]


class StateMemo:
    """Responses of the states already evaluated, looked up by the state itself.

    A state is (time, longitude, latitude, course, speed over ground), compared bit for bit;
    its response — the sampled metocean, the depth, the sea state relative to the vessel and
    the motions — depends on nothing else once the metocean, bathymetry, vessel and engine
    settings are fixed. A memo belongs to one such *physics context*; the caller keys memos on
    it (the app: the input files' identities and the engine settings, see
    ``owm_panel.app.state``). Re-running a plan whose route, speeds or work duration changed
    then samples and evaluates only the states that changed: an edit of the last leg leaves
    every earlier state, the work at the site and the grid's transits as they were.

    Exact, not an approximation: a state found returns the values computed for the same bits.
    Thread-safe; bounded (``max_states``: a memo over the limit starts afresh).

    Parameters
    ----------
    max_states : int
        Largest number of states held (≈ 200 B each for a deterministic run).
    """

    def __init__(self, *, max_states: int = 400_000):
        self.max_states = int(max_states)
        self._lock = threading.Lock()
        self._clear()

    def _clear(self):
        self._hash = np.empty(0, np.uint64)  # sorted
        self._keys = np.empty((5, 0), np.int64)  # in the order of _hash
        self._values: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return int(self._hash.size)

    @staticmethod
    def _state_keys(times, lon, lat, course, sog) -> np.ndarray:
        cols = [np.asarray(times, "datetime64[ns]").astype(np.int64)]
        # + 0.0 turns −0.0 into 0.0: the same state must have the same bits
        cols += [(np.asarray(v, np.float64) + 0.0).view(np.int64) for v in (lon, lat, course, sog)]
        return np.stack(cols)

    @staticmethod
    def _hash_keys(keys) -> np.ndarray:
        h = np.full(keys.shape[1], 0x9E3779B97F4A7C15, np.uint64)
        for col in keys.view(np.uint64):
            h ^= col
            h *= np.uint64(0xBF58476D1CE4E5B9)  # wraps modulo 2**64, as a hash mix should
            h ^= h >> np.uint64(31)
        return h

    def evaluate(self, points, compute):
        """``compute(*points)`` for the states not held yet, stored; the held ones copied.

        Parameters
        ----------
        points : tuple of (n,) arrays
            Distinct states: times [datetime64], lon [°E], lat [°N], course [°], SOG [m s⁻¹].
        compute : callable
            ``compute(times, lon, lat, course, sog)`` → dict of arrays (…, m) for m states.

        Returns
        -------
        dict of numpy.ndarray, each (…, n)
        """
        keys = self._state_keys(*points)
        h = self._hash_keys(keys)
        with self._lock:  # a consistent snapshot; the computation runs unlocked
            stored_hash, stored_keys, stored = self._hash, self._keys, self._values
        at = np.minimum(np.searchsorted(stored_hash, h), max(stored_hash.size - 1, 0))
        found = np.zeros(h.size, bool)
        if stored_hash.size:
            found = (stored_hash[at] == h) & (stored_keys[:, at] == keys).all(axis=0)
        miss = np.nonzero(~found)[0]
        new = compute(*(np.asarray(p)[miss] for p in points)) if miss.size else None
        out = {}
        names = new.keys() if new is not None else stored.keys()
        for k in names:
            like = new[k] if new is not None else stored[k]
            arr = np.empty((*like.shape[:-1], h.size), like.dtype)
            if found.any():
                arr[..., found] = stored[k][..., at[found]]
            if miss.size:
                arr[..., miss] = new[k]
            out[k] = arr
        if miss.size:
            self._add(keys[:, miss], h[miss], new)
        return out

    def _add(self, keys, h, values):
        with self._lock:
            if self._values and (set(self._values) != set(values) or any(
                    self._values[k].shape[:-1] != v.shape[:-1] for k, v in values.items())):
                self._clear()  # other quantities or ensemble size: not the same context
            if self._hash.size + h.size > self.max_states:
                self._clear()
                if h.size > self.max_states:
                    return  # a run larger than the memo (a long hindcast): not held
            if not self._values:
                order = np.argsort(h, kind="stable")
                self._hash, self._keys = h[order], keys[:, order]
                self._values = {k: np.ascontiguousarray(v[..., order]) for k, v in values.items()}
                return
            allh = np.concatenate([self._hash, h])
            order = np.argsort(allh, kind="stable")
            self._hash = allh[order]
            self._keys = np.concatenate([self._keys, keys], axis=1)[:, order]
            self._values = {k: np.concatenate([self._values[k], v], axis=-1)[..., order]
                            for k, v in values.items()}


def trip_timeline(route_out: Route, route_in: Route, *, operation_s, time_step_s,
                  site_heading) -> Timeline:
    """The shared timeline of a trip with prescribed speeds: sail-out, operation, sail-in.

    Parameters
    ----------
    route_out, route_in : Route
        Port → site and site → port; ``route_in`` must start where ``route_out`` ends.
    operation_s : float
        Time at the site. [s]
    time_step_s : float
        Step. The last step of the trip is its arrival time. [s]
    site_heading : float
        Vessel heading at the site (bow against the boat landing). [°]

    Notes
    -----
    Steps are at τ = 0, Δt, 2Δt, … and at the arrival back in port. A step belongs to the
    sail-out while τ < T_out, to the operation while τ ≤ T_out + T_op, then to the sail-in.
    """
    if not time_step_s > 0:
        raise InputError(f"time_step = {time_step_s!r} s; expected > 0")
    if operation_s < 0:
        raise InputError(f"operation duration = {operation_s!r} s; expected ≥ 0")
    gap = np.hypot(route_out.lon[-1] - route_in.lon[0], route_out.lat[-1] - route_in.lat[0])
    if gap > 1e-6:
        raise RouteError(
            f"route '{route_in.name}' starts at ({route_in.lon[0]}, {route_in.lat[0]}) but route "
            f"'{route_out.name}' ends at ({route_out.lon[-1]}, {route_out.lat[-1]}); expected the "
            "way back to start at the site"
        )
    t_out = route_out.duration
    t_site = t_out + float(operation_s)
    total = t_site + route_in.duration
    tau = np.arange(0.0, total, float(time_step_s))
    tau = np.append(tau, total) if total - tau[-1] > 1e-9 else tau
    phase = np.where(tau < t_out, 0, np.where(tau <= t_site, 1, 2)).astype(np.int8)
    out = route_out.track(tau)
    back = route_in.track(tau - t_site)
    at_site = phase == 1
    inbound = phase == 2
    # at the site: exactly the site waypoint (so these states coincide with the site series)
    lon = np.where(inbound, back.lon, np.where(at_site, route_out.lon[-1], out.lon))
    lat = np.where(inbound, back.lat, np.where(at_site, route_out.lat[-1], out.lat))
    course = np.where(inbound, back.course, np.where(at_site, site_heading % 360.0, out.course))
    speed = np.where(inbound, back.speed, np.where(at_site, 0.0, out.speed))
    return Timeline(*(a[None, :] for a in (tau, lon, lat, course, speed, phase)))


def evaluate_agents(met, bathymetry, eng, departures, timeline: Timeline, *,
                    measure="mean_abs", msi_channel="heave", spreading=None, progress=None,
                    memo: StateMemo | None = None):
    """Metocean, sea states and responses of every agent at every step.

    Parameters
    ----------
    met : xarray.Dataset
        Standard metocean dataset (docs/conventions.md).
    bathymetry : xarray.Dataset
        Bathymetry grid (``elevation``).
    eng : DirectEngine or CachedEngine
        Response engine.
    departures : array-like of datetime64, shape (n_trip,)
        Start time of each agent.
    timeline : Timeline
        One shared row or one row per agent.
    measure, msi_channel : str
        MSI acceleration measure and channel (:func:`owm_panel.engine.motion_summary`).
    spreading : tuple (s, n_directions), optional
        cos-2s directional spreading of both partitions; ``None`` is long-crested (the seed).
    memo : StateMemo, optional
        States evaluated before in the same physics context (same metocean, bathymetry,
        engine, ``measure``, ``msi_channel`` and ``spreading``): only the others are sampled
        and evaluated.

    Returns
    -------
    dict of numpy.ndarray, each (…, n_trip, n_step)
        The sampled metocean variables, ``depth``, ``hs``, ``speed_through_water``, the engine's
        motion summary and ``state_unknown``. A leading member axis appears for ensembles.
    """
    dep = np.asarray(departures, dtype="datetime64[ns]")
    n_trip, n_step = dep.size, timeline.n_step
    tau_ns = (timeline.tau * 1e9).round().astype("timedelta64[ns]")  # (n_row, n_step)
    rows = np.stack([getattr(timeline, f) for f in ("lon", "lat", "course", "speed")])
    # Agents at the same place with the same course and speed at the same time (the vessels
    # waiting at the site, whose operation windows overlap by hours) share one state: each
    # distinct (time, kinematics) is evaluated once. Exact, not an approximation.
    kinds, place = np.unique(rows.reshape(4, -1), axis=1, return_inverse=True)
    place = place.reshape(timeline.tau.shape)
    first, inverse = _distinct_states(dep, tau_ns, place)
    # the distinct states' kinematics from the timeline's rows: the (trip, step) arrays of
    # time, position, course and speed are never formed
    trip, step = np.divmod(first, n_step)
    row = trip if timeline.tau.shape[0] > 1 else 0
    points = (dep[trip] + tau_ns[row, step], *(r[row, step] for r in rows))

    def compute(*points, at=None, course_trig=None):
        return _evaluate_points(met, bathymetry, eng, *points, at=at, course_trig=course_trig,
                                measure=measure, msi_channel=msi_channel, spreading=spreading,
                                progress=progress)

    if memo is None:
        # the few distinct positions and courses (a few hundred along a route): the
        # metocean's spatial weights, the depth and sin, cos of the course are found once each
        spots, spot = np.unique(kinds[:2], axis=1, return_inverse=True)
        kind = place[row, step]
        psi = np.deg2rad(kinds[2])
        res = compute(*points, at=(*spots, spot.ravel()[kind]),
                      course_trig=(np.sin(psi).take(kind), np.cos(psi).take(kind)))
    else:
        res = memo.evaluate(points, compute)
    out = {}
    for k in list(res):
        v = res.pop(k)  # freed as soon as it is spread: the next output may reuse its memory
        out[k] = np.take(v, inverse, axis=-1).reshape(*v.shape[:-1], n_trip, n_step)
    return out


def _distinct_states(dep, tau_ns, place):
    """The distinct (time, place) states of agents departing at ``dep`` along a timeline.

    Parameters
    ----------
    dep : numpy.ndarray of datetime64[ns], shape (n_trip,)
        Departures.
    tau_ns : numpy.ndarray of timedelta64[ns], shape (n_row, n_step)
        Time since departure; one shared row or one per agent.
    place : numpy.ndarray of int, shape (n_row, n_step)
        Index of the distinct (position, course, speed) of every step.

    Returns
    -------
    first : numpy.ndarray of intp, shape (n_state,)
        Flat (trip, step) index of the first occurrence of every distinct state, in the order
        of (time, place).
    inverse : numpy.ndarray of intp, shape (n_trip · n_step,)
        Distinct state of every (trip, step).
    """
    n_place = int(place.max()) + 1
    # one (trip, step) array: times as int64 ns from the earliest, turned in place into the
    # key time · n_place + place
    key = dep.astype(np.int64)[:, None] + tau_ns.astype(np.int64)
    if key.size == 0:
        return np.empty(0, np.intp), np.empty(0, np.intp)
    key -= key.min()
    if key.max() > (np.iinfo(np.int64).max - n_place) // n_place:
        # a span of times too long for the combined key (≈ 20 months with 176 places):
        # number the distinct times first (exact, a sort more)
        _, codes = np.unique(key, return_inverse=True)
        key = codes.reshape(key.shape).astype(np.int64)
    key *= n_place
    key += place
    _, first, inverse = np.unique(key.ravel(), return_index=True, return_inverse=True)
    return first, inverse.ravel()


def _evaluate_points(met, bathymetry, eng, times, lon, lat, course, sog, *, measure,
                     msi_channel, spreading, progress, at=None, course_trig=None):
    """:func:`evaluate_agents` on flat arrays of distinct points; ``at`` = (lon, lat, index):
    the points' distinct positions [°E, °N] and the position of each point, optional;
    ``course_trig``: see :func:`_respond`."""
    if at is None:
        got = metocean.sample(met, times, lon, lat, bathymetry=bathymetry)
    else:
        # the slab and the coverage checks from the points themselves, as metocean.sample
        t_ns = np.asarray(times, dtype="datetime64[ns]").view(np.int64)
        sampler = metocean.Sampler(met, bathymetry=bathymetry, window=(t_ns, lon, lat))
        got = sampler(times, at[0], at[1], at=at[2])
    dry = np.nan_to_num(got["depth"], nan=1.0) <= 0
    if dry.any():
        i = int(np.argmax(dry)) % lon.size
        raise RouteError(
            f"{int(dry.sum())} state(s) with water depth ≤ 0 m (first at {lon[i]:.4f}° E, "
            f"{lat[i]:.4f}° N, {np.datetime_as_string(times[i], unit='m')}): the track crosses "
            "land or a drying flat at low water"
        )
    return _respond(got, eng, course, sog, measure=measure, msi_channel=msi_channel,
                    spreading=spreading, progress=progress, course_trig=course_trig)


def _respond(got, eng, course, sog, *, measure, msi_channel, spreading, progress=None,
             course_trig=None):
    """Responses of sampled metocean states for a vessel on ``course`` at ``sog``.

    ``got`` holds arrays (…, n) from :func:`owm_panel.metocean.sample`; ``course`` and ``sog``
    broadcast against them (an extra leading axis of candidate speeds is allowed);
    ``course_trig`` = (sin ψ, cos ψ) of ``course`` [°] when at hand, broadcasting as it does.
    """
    shape = np.broadcast_shapes(got["hs_sea"].shape, np.shape(sog), np.shape(course))
    got = {k: np.broadcast_to(v, shape) for k, v in got.items()}
    course = np.broadcast_to(course, shape)
    if course_trig is None:
        psi = np.deg2rad(course)
        course_trig = np.sin(psi), np.cos(psi)
    sin_psi, cos_psi = course_trig
    cur = np.deg2rad(got["current_dir"])
    # current (going-to) projected on the course, so U = SOG − current·ê_course
    along = got["current_speed"] * (np.sin(cur) * sin_psi + np.cos(cur) * cos_psi)
    stw = np.broadcast_to(sog - along, shape)
    beta = np.stack(
        [spectra.relative_heading(course, got["dir_sea"]),
         spectra.relative_heading(course, got["dir_swell"])], axis=-1,
    )
    states = engine.SeaStates.from_partitions(
        hs=np.stack([got["hs_sea"], got["hs_swell"]], axis=-1).reshape(-1, 2),
        tp=np.stack([got["tp_sea"], got["tp_swell"]], axis=-1).reshape(-1, 2),
        beta=beta.reshape(-1, 2),
        speed=stw.ravel(),
        depth=got["depth"].ravel(),
    )
    if spreading is not None:
        offsets, weights = spectra.cos2s_weights(*spreading)
        states = states.spread(offsets, weights)
    moments, clamped = eng.moments(states, progress=progress)
    summary = engine.motion_summary(eng.tables, moments, measure=measure,
                                    msi_channel=msi_channel)  # fmt: skip
    out = dict(got)
    out["hs"] = spectra.hs_total(got["hs_sea"], got["hs_swell"])
    out["speed_through_water"] = stw
    for k, v in summary.items():
        out[k] = v.reshape(shape)
    out["rao_clamped"] = clamped.reshape(shape)
    out["state_unknown"] = states.unknown().reshape(shape)
    return out


def _shared_rows(a):
    """The smallest array that broadcasts back to ``a``: every axis that ``a`` only repeats
    (stride 0, as a broadcast timeline row has along the trips) cut to length 1. No copy."""
    a = np.asarray(a)
    return a[tuple(slice(0, 1) if n > 1 and st == 0 else slice(None)
                   for n, st in zip(a.shape, a.strides, strict=True))]


def _dose(weighted_rms, phase, tau):
    """MSDV accumulated from the start of each transit phase; NaN during the operation and,
    within a transit, from its first unknown state on (a dose with a gap is not known).

    Parameters
    ----------
    weighted_rms : numpy.ndarray (…, n_trip, n_step)
        W_f-weighted rms vertical acceleration per step. [m s⁻²]
    phase, tau : numpy.ndarray
        :data:`PHASES` code and time since departure [s] (no NaN), broadcasting against
        ``weighted_rms``: one shared timeline row or one row per trip.

    Returns
    -------
    numpy.ndarray (…, n_trip, n_step)
        The dose [m s⁻¹·⁵].
    """
    # the phase bookkeeping on the timeline's own rows (one row for a shared timeline): only
    # the dose itself is a (…, trip, step) array, made once and updated in place
    phase, tau = np.broadcast_arrays(_shared_rows(phase), _shared_rows(tau))
    dt = np.diff(tau, axis=-1, prepend=tau[..., :1])
    transit = (phase == 0) | (phase == 2)
    steps = np.arange(phase.shape[-1])
    change = np.diff(phase, axis=-1, prepend=-9) != 0
    start = np.maximum.accumulate(np.where(change, steps, 0), axis=-1)
    before = start - 1  # the last step of the previous phase
    head = (1,) * (weighted_rms.ndim - phase.ndim)
    at = np.maximum(before, 0).reshape(head + before.shape)
    cum = np.nan_to_num(weighted_rms)
    np.square(cum, out=cum)
    cum *= dt
    np.copyto(cum, 0.0, where=~transit)
    np.cumsum(cum, axis=-1, out=cum)
    dose = np.take_along_axis(cum, at, axis=-1)
    np.copyto(dose, 0.0, where=before < 0)
    np.subtract(cum, dose, out=dose)
    del cum
    np.clip(dose, 0.0, None, out=dose)
    np.sqrt(dose, out=dose)
    known = transit
    missing = np.isnan(weighted_rms)
    missing &= transit
    if missing.any():  # rare (no data): a step counts while no state of its phase is missing
        gaps = np.cumsum(missing, axis=-1, dtype=np.int32)
        gap_base = np.take_along_axis(gaps, at, axis=-1)
        np.copyto(gap_base, 0, where=before < 0)
        known = transit & (gaps == gap_base)
    np.copyto(dose, np.nan, where=~known)
    return dose


def simulate_trips(met, bathymetry, eng, *, route_out: Route, route_in: Route, departures,
                   operation_s, time_step_s=60.0, landings=(180.0,), measure="mean_abs",
                   msi_channel="heave", spreading=None, scenario_text="", progress=None,
                   memo: StateMemo | None = None):
    """Simulate every departure of a plan and return the trips dataset (dims trip × step).

    Parameters
    ----------
    met, bathymetry : xarray.Dataset
        Standard metocean dataset and bathymetry grid.
    eng : DirectEngine or CachedEngine
        Response engine.
    route_out, route_in : Route
        Port → site and site → port.
    departures : array-like of datetime64
        Departure times from the port.
    operation_s : float
        Time at the site. [s]
    time_step_s : float
        Step. [s]
    landings : tuple of float
        Orientations of the boat landings on the monopile (the direction the ladder faces,
        clockwise from North). The vessel pushes its bow against the ladder, so its heading is
        the orientation + 180°. Each trip uses the landing with the lowest maximum bow heave
        during its operation (beyond the seed, which has one landing facing 180°). [°]
    measure, msi_channel, spreading, memo :
        See :func:`evaluate_agents`.
    scenario_text : str
        The scenario file that produced the run, stored in the result's attributes.

    Returns
    -------
    xarray.Dataset
        The trips dataset of docs/conventions.md.
    """
    dep = np.asarray(departures, dtype="datetime64[ns]")
    if dep.size == 0:
        raise InputError("no departures: the schedule selects no departure time")
    landings = tuple(float(x) for x in landings)
    if not landings:
        raise InputError("landings is empty; expected at least one boat-landing orientation [°]")
    headings = [(o + 180.0) % 360.0 for o in landings]
    tl = trip_timeline(route_out, route_in, operation_s=operation_s, time_step_s=time_step_s,
                       site_heading=headings[0])  # fmt: skip
    res = evaluate_agents(met, bathymetry, eng, dep, tl, measure=measure,
                          msi_channel=msi_channel, spreading=spreading, progress=progress,
                          memo=memo)
    chosen = np.zeros(res["bow"].shape[:-1], dtype=np.int16)
    site = tl.phase[0] == 1
    if len(headings) > 1 and site.any():
        # the operation steps again for every other landing heading; keep the best per trip
        sub = Timeline(*(getattr(tl, f)[:, site] for f in
                         ("tau", "lon", "lat", "course", "speed", "phase")))  # fmt: skip
        best = np.nanmax(np.where(res["state_unknown"][..., site], np.inf, res["bow"][..., site]),
                         axis=-1)
        alt = {}
        for j, h in enumerate(headings[1:], start=1):
            s2 = Timeline(sub.tau, sub.lon, sub.lat, np.full_like(sub.course, h), sub.speed,
                          sub.phase)
            alt[j] = evaluate_agents(met, bathymetry, eng, dep, s2, measure=measure,
                                     msi_channel=msi_channel, spreading=spreading, memo=memo)
            m = np.nanmax(np.where(alt[j]["state_unknown"], np.inf, alt[j]["bow"]), axis=-1)
            better = m < best
            chosen = np.where(better, j, chosen)
            best = np.where(better, m, best)
        for j, r in alt.items():
            pick = (chosen == j)[..., None]
            for k, v in r.items():
                full = res[k][..., site]
                res[k][..., site] = np.where(pick, v, full)
    tau = np.broadcast_to(tl.tau, (dep.size, tl.n_step))
    course = np.broadcast_to(tl.course, tau.shape)
    if len(headings) > 1:
        hsel = np.asarray(headings)[chosen]
        course = np.where(site, hsel[..., None], np.broadcast_to(course, (*hsel.shape, tl.n_step)))
    kin = {"tau": tau, "phase": tl.phase, "lon": tl.lon, "lat": tl.lat, "course": course,
           "speed_over_ground": tl.speed}
    attrs = {"engine": eng.name, "msi_measure": measure, "msi_channel": msi_channel,
             "time_step_s": float(time_step_s), "operation_s": float(operation_s),
             "sail_out_s": route_out.duration, "sail_in_s": route_in.duration,
             "scenario": scenario_text}
    return _trips_dataset(dep, kin, res, np.asarray(landings)[chosen], attrs)


def _trips_dataset(dep, kin, res, landing, attrs):
    """The trips/1 dataset from per-(trip, step) kinematics ``kin`` and responses ``res``."""
    dims = ("trip", "step")
    n_step = kin["tau"].shape[-1]
    lead = res["bow"].shape[:-2]
    ldims = ("member",) * len(lead)
    shape = (dep.size, n_step)
    # times from the timeline's own rows (one for a shared timeline), one (trip, step) array
    tau = np.nan_to_num(_shared_rows(kin["tau"]))
    phase = _shared_rows(kin["phase"])
    tau_ns = np.where(phase >= 0, tau * 1e9, 0).round().astype("timedelta64[ns]")
    time = dep[:, None] + tau_ns
    if (phase < 0).any():
        np.copyto(time, np.datetime64("NaT", "ns"), where=np.broadcast_to(phase < 0, shape))
    course = kin["course"]
    data = {
        "time": (dims, time),
        "phase": (dims, np.broadcast_to(phase, shape).astype(np.int8)),
        "lon": (dims, np.broadcast_to(kin["lon"], shape)),
        "lat": (dims, np.broadcast_to(kin["lat"], shape)),
        "course": (ldims + dims if np.ndim(course) > 2 else dims, np.broadcast_to(
            course, (*lead, *shape) if np.ndim(course) > 2 else shape)),
        "speed_over_ground": (dims, np.broadcast_to(kin["speed_over_ground"], shape)),
        "landing": ((*ldims, "trip"), landing),
    }
    if "planned_speed" in kin:
        data["planned_speed"] = (dims, kin["planned_speed"])
    for k in (*_METOCEAN, "hs", "depth", "speed_through_water", "msi", "frequency_msi",
              "acceleration_msi", "msi_out_of_range", "rao_clamped", "state_unknown"):
        data[k] = (ldims + dims, res[k])
    data["bow_heave"] = (ldims + dims, res["bow"])
    for ch in ("heave", "roll", "pitch"):
        if ch in res:
            data[ch] = (ldims + dims, res[ch])
    data["msdv"] = (ldims + dims, _dose(res["weighted_rms"], phase, tau))
    ds = xr.Dataset(
        data,
        coords={"departure": ("trip", dep), "trip": np.arange(dep.size),
                "step": np.arange(n_step)},
        attrs={"owm_panel_schema": "trips/1", "owm_panel_version": __version__, **attrs},
    )
    set_attributes(ds)
    ds["msi_out_of_range"].attrs["note"] = (
        "mean encounter frequency outside 0.083–0.7 Hz, the O'Hanlon & McCauley fit's range")
    ds["rao_clamped"].attrs["long_name"] = "state outside the RAO table (clamped to its edge)"
    ds["state_unknown"].attrs["long_name"] = "state could not be computed (no data)"
    return ds


@dataclass(frozen=True)
class SpeedRule:
    """A skipper's rule: slow down (to a floor) while the comfort target would be exceeded.

    Parameters
    ----------
    target : {"msi", "msdv"}
        ``"msi"``: keep the MSI of the current state ≤ ``limit`` [%]; ``"msdv"``: keep the dose
        projected to the end of the transit (dose so far, plus the current weighted acceleration
        over the remaining distance at that speed) ≤ ``limit`` [m s⁻¹·⁵].
    limit : float
        Comfort target, > 0.
    floor_kn : float
        Lowest speed over ground the rule may choose, > 0. [kn]
    levels : int
        Candidate speeds evaluated per step, evenly spaced from the planned speed down to the
        floor (≥ 2).
    phases : tuple of str
        Transits the rule applies to: ``"sail-out"`` and/or ``"sail-in"``.

    Notes
    -----
    Per step and agent the highest candidate speed meeting the target is taken; if none does,
    the floor (MSI rule) or the speed with the lowest projected dose (MSDV rule). The rule never
    sails faster than planned and never slower than the floor. Where the state is unknown (no
    data) the planned speed is kept and the state stays unknown.
    """

    target: str = "msi"
    limit: float = 25.0
    floor_kn: float = 8.0
    levels: int = 6
    phases: tuple = ("sail-out",)

    def __post_init__(self):
        if self.target not in ("msi", "msdv"):
            raise InputError(f"speed rule target {self.target!r}; expected 'msi' or 'msdv'")
        if not (np.isfinite(self.limit) and self.limit > 0):
            raise InputError(f"speed rule limit = {self.limit!r}; expected > 0")
        if not (np.isfinite(self.floor_kn) and self.floor_kn > 0):
            raise InputError(f"speed rule floor = {self.floor_kn!r} kn; expected > 0")
        if int(self.levels) < 2:
            raise InputError(f"speed rule levels = {self.levels!r}; expected ≥ 2")
        bad = [p for p in self.phases if p not in ("sail-out", "sail-in")]
        if bad or not self.phases:
            raise InputError(f"speed rule phases {list(self.phases)!r}; expected 'sail-out' "
                             "and/or 'sail-in'")  # fmt: skip


def _choose_speed(rule, out, candidates, dose2, remaining):
    """Index of the chosen candidate per agent (candidates on axis 0, fastest first)."""
    n_lv = candidates.shape[0]
    if rule.target == "msi":
        ok = out["msi"] <= rule.limit
        fallback = np.full(ok.shape[1], n_lv - 1)
    else:
        a2 = np.nan_to_num(out["weighted_rms"], nan=np.inf) ** 2
        projected = dose2[None, :] + a2 * remaining[None, :] / candidates
        ok = projected <= rule.limit**2
        fallback = np.argmin(projected, axis=0)
    pick = np.where(ok.any(axis=0), np.argmax(ok, axis=0), fallback)
    unknown = out["state_unknown"].any(axis=0)
    return np.where(unknown, 0, pick)


def simulate_adaptive(met, bathymetry, eng, *, route_out: Route, route_in: Route, departures,
                      operation_s, rule: SpeedRule, time_step_s=60.0, landings=(180.0,),
                      measure="mean_abs", msi_channel="heave", spreading=None,
                      scenario_text="", progress=None):
    """Simulate every departure with a speed-adaptation rule: agents with their own timelines.

    All agents advance together in one time loop, vectorised over agents: at each step, every
    agent in transit evaluates its state at ``rule.levels`` candidate speeds at once, takes the
    one :class:`SpeedRule` allows and moves on by that speed × Δt along its route; an agent at
    the site works ``operation_s`` and leaves; later arrivals mean later returns. Steps after an
    agent is back are padding (phase −1). Parameters and result as :func:`simulate_trips`, plus
    ``planned_speed (trip, step)`` (the leg's planned speed over ground).
    """
    dep = np.asarray(departures, dtype="datetime64[ns]")
    if dep.size == 0:
        raise InputError("no departures: the schedule selects no departure time")
    if "member" in met.dims:
        raise InputError("speed adaptation runs deterministic metocean data (no 'member' dim)")
    landings = tuple(float(x) for x in landings)
    headings = np.array([(o + 180.0) % 360.0 for o in landings])
    dt = float(time_step_s)
    floor = rule.floor_kn * KNOT
    slowest = min(floor, min(route_out.speeds_kn + route_in.speeds_kn) * KNOT)
    n_max = int(np.ceil((route_out.length + route_in.length) / slowest / dt
                        + operation_s / dt)) + 3  # fmt: skip
    n = dep.size
    kin = {k: np.full((n, n_max), np.nan) for k in ("tau", "lon", "lat", "course",
                                                     "speed_over_ground", "planned_speed")}
    kin["phase"] = np.full((n, n_max), -1, dtype=np.int8)
    res: dict = {}
    site_bow = np.full((len(landings), n, n_max), np.nan)
    site_res: list[dict] = [{} for _ in landings]
    ph = np.zeros(n, dtype=np.int8)
    dist = np.zeros(n)
    t = np.zeros(n)
    worked = np.zeros(n)
    dose2 = np.zeros(n)
    kw = dict(measure=measure, msi_channel=msi_channel, spreading=spreading)
    sampler = metocean.Sampler(met, bathymetry=bathymetry)  # stacked once, sampled every step

    def store(target, rows, k, out):
        for key, v in out.items():
            arr = target.get(key)
            if arr is None:
                arr = target[key] = np.full((n, n_max), np.nan if v.dtype.kind == "f" else 0,
                                            dtype=v.dtype)  # fmt: skip
            arr[rows, k] = v

    for k in range(n_max):
        live = ph >= 0
        if not live.any():
            break
        times = dep + (t * 1e9).round().astype("timedelta64[ns]")
        kin["tau"][live, k] = t[live]
        kin["phase"][live, k] = ph[live]
        # where every live agent is, then one metocean sample for all of them
        groups, lons, lats = [], [], []
        for code, route in ((0, route_out), (2, route_in)):
            rows = np.nonzero(ph == code)[0]
            if rows.size:
                lon, lat, course, plan, _ = route.at_distance(dist[rows])
                groups.append((code, route, rows, course, plan))
                lons.append(lon)
                lats.append(lat)
        site_rows = np.nonzero(ph == 1)[0]
        lons.append(np.full(site_rows.size, route_out.lon[-1]))
        lats.append(np.full(site_rows.size, route_out.lat[-1]))
        order = np.concatenate([g[2] for g in groups] + [site_rows])
        lon_all, lat_all = np.concatenate(lons), np.concatenate(lats)
        sampled = sampler(times[order], lon_all, lat_all)
        start = 0
        for code, route, rows, course, plan in groups:
            sl = slice(start, start + rows.size)
            start += rows.size
            got = {key: v[sl] for key, v in sampled.items()}
            name = "sail-out" if code == 0 else "sail-in"
            if name in rule.phases:
                frac = np.linspace(0.0, 1.0, int(rule.levels))[:, None]
                cand = plan[None, :] - (plan - np.minimum(plan, floor))[None, :] * frac
            else:
                cand = plan[None, :]
            out = _respond(got, eng, course, cand, **kw)
            if cand.shape[0] > 1:
                pick = _choose_speed(rule, out, cand, dose2[rows], route.length - dist[rows])
            else:
                pick = np.zeros(rows.size, dtype=int)
            col = np.arange(rows.size)
            chosen = {key: v[pick, col] for key, v in out.items()}
            store(res, rows, k, chosen)
            v = cand[pick, col]
            kin["lon"][rows, k], kin["lat"][rows, k] = lon_all[sl], lat_all[sl]
            kin["course"][rows, k] = course
            kin["speed_over_ground"][rows, k] = v
            kin["planned_speed"][rows, k] = plan
            dose2[rows] += np.nan_to_num(chosen["weighted_rms"]) ** 2 * dt
            # legs crossed inside the step are sailed at their own planned speeds × v/plan
            dist[rows] = route.advance(dist[rows], dt, factor=v / plan, floor=floor)
            arrived = rows[dist[rows] >= route.length - 1e-6]
            ph[arrived] = 1 if code == 0 else -1
            dist[arrived] = 0.0
            dose2[arrived] = 0.0
        rows = site_rows
        if rows.size:
            got = {key: v[start:] for key, v in sampled.items()}
            for j, h in enumerate(headings):
                out = _respond(got, eng, np.full(rows.size, h), np.zeros(rows.size), **kw)
                store(site_res[j], rows, k, out)
                site_bow[j, rows, k] = np.where(out["state_unknown"], np.inf, out["bow"])
            kin["lon"][rows, k] = route_out.lon[-1]
            kin["lat"][rows, k] = route_out.lat[-1]
            kin["speed_over_ground"][rows, k] = 0.0
            kin["planned_speed"][rows, k] = 0.0
            worked[rows] += dt
            done = rows[worked[rows] >= operation_s - 1e-9]
            ph[done] = 2
        t[live] += dt
        if progress is not None:
            progress(k + 1, n_max)
    # the best landing per trip, as in simulate_trips
    peak = np.where(np.isnan(site_bow), -np.inf, site_bow).max(axis=-1)
    best = np.argmin(peak, axis=0)
    at_site = kin["phase"] == 1
    for key in site_res[0]:
        stacked = np.stack([r[key] for r in site_res])
        pickd = np.take_along_axis(stacked, best[None, :, None], axis=0)[0]
        base = res.setdefault(key, np.full_like(pickd, np.nan if pickd.dtype.kind == "f" else 0))
        res[key] = np.where(at_site, pickd, base)
    kin["course"] = np.where(at_site, headings[best][:, None], kin["course"])
    for key, v in res.items():
        if v.dtype == bool:
            continue
        res[key] = np.where(kin["phase"] >= 0, v, np.nan) if v.dtype.kind == "f" else v
    used = int(np.max(np.nonzero((kin["phase"] >= 0).any(axis=0))[0])) + 1
    kin = {key: v[:, :used] for key, v in kin.items()}
    res = {key: v[:, :used] for key, v in res.items()}
    attrs = {"engine": eng.name, "msi_measure": measure, "msi_channel": msi_channel,
             "time_step_s": dt, "operation_s": float(operation_s),
             "sail_out_s": route_out.duration, "sail_in_s": route_in.duration,
             "scenario": scenario_text,
             "speed_rule": (f"{rule.target} ≤ {rule.limit:g}, floor {rule.floor_kn:g} kn, "
                            f"{rule.levels} levels, {'/'.join(rule.phases)}")}
    return _trips_dataset(dep, kin, res, np.asarray(landings)[best], attrs)
