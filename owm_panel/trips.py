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

from dataclasses import dataclass

import numpy as np
import xarray as xr

from . import __version__, engine, metocean, spectra
from .errors import InputError, RouteError
from .nomenclature import set_attributes
from .route import Route

__all__ = ["PHASES", "Timeline", "evaluate_agents", "simulate_trips", "trip_timeline"]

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
    lon = np.where(inbound, back.lon, out.lon)
    lat = np.where(inbound, back.lat, out.lat)
    course = np.where(inbound, back.course, np.where(at_site, site_heading % 360.0, out.course))
    speed = np.where(inbound, back.speed, np.where(at_site, 0.0, out.speed))
    return Timeline(*(a[None, :] for a in (tau, lon, lat, course, speed, phase)))


def evaluate_agents(met, bathymetry, eng, departures, timeline: Timeline, *,
                    measure="mean_abs", msi_channel="heave", spreading=None, progress=None):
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

    Returns
    -------
    dict of numpy.ndarray, each (…, n_trip, n_step)
        The sampled metocean variables, ``depth``, ``hs``, ``speed_through_water``, the engine's
        motion summary and ``state_unknown``. A leading member axis appears for ensembles.
    """
    dep = np.asarray(departures, dtype="datetime64[ns]")
    n_trip, n_step = dep.size, timeline.n_step
    tau_ns = (timeline.tau * 1e9).round().astype("timedelta64[ns]")
    times = (dep[:, None] + tau_ns).ravel()
    rows = np.stack([getattr(timeline, f) for f in ("lon", "lat", "course", "speed")])
    kin = [np.broadcast_to(r, (n_trip, n_step)).ravel() for r in rows]
    # Agents at the same place with the same course and speed at the same time (the vessels
    # waiting at the site, whose operation windows overlap by hours) share one state: each
    # distinct (time, kinematics) is evaluated once. Exact, not an approximation.
    _, place = np.unique(rows.reshape(4, -1), axis=1, return_inverse=True)
    place = np.broadcast_to(place.reshape(timeline.tau.shape), (n_trip, n_step)).ravel()
    key = times.astype(np.int64) * (int(place.max()) + 1) + place
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    res = _evaluate_points(met, bathymetry, eng, times[first], *(k[first] for k in kin),
                           measure=measure, msi_channel=msi_channel, spreading=spreading,
                           progress=progress)  # fmt: skip
    return {k: v[..., inverse.ravel()].reshape(*v.shape[:-1], n_trip, n_step)
            for k, v in res.items()}


def _evaluate_points(met, bathymetry, eng, times, lon, lat, course, sog, *, measure,
                     msi_channel, spreading, progress):
    """:func:`evaluate_agents` on flat arrays of distinct points."""
    got = metocean.sample(met, times, lon, lat, bathymetry=bathymetry)
    shape = got["hs_sea"].shape
    psi = np.deg2rad(course)
    cur = np.deg2rad(got["current_dir"])
    # current (going-to) projected on the course, so U = SOG − current·ê_course
    along = got["current_speed"] * (np.sin(cur) * np.sin(psi) + np.cos(cur) * np.cos(psi))
    stw = sog - along
    beta = np.stack(
        [spectra.relative_heading(course, got["dir_sea"]),
         spectra.relative_heading(course, got["dir_swell"])], axis=-1,
    )
    states = engine.SeaStates.from_partitions(
        hs=np.stack([got["hs_sea"], got["hs_swell"]], axis=-1).reshape(-1, 2),
        tp=np.stack([got["tp_sea"], got["tp_swell"]], axis=-1).reshape(-1, 2),
        beta=beta.reshape(-1, 2),
        speed=np.broadcast_to(stw, shape).ravel(),
        depth=got["depth"].ravel(),
    )
    dry = np.nan_to_num(states.depth, nan=1.0) <= 0
    if dry.any():
        i = int(np.argmax(dry)) % lon.size
        raise RouteError(
            f"{int(dry.sum())} state(s) with water depth ≤ 0 m (first at {lon[i]:.4f}° E, "
            f"{lat[i]:.4f}° N, {np.datetime_as_string(times[i], unit='m')}): the track crosses "
            "land or a drying flat at low water"
        )
    if spreading is not None:
        offsets, weights = spectra.cos2s_weights(*spreading)
        states = states.spread(offsets, weights)
    moments, clamped = eng.moments(states, progress=progress)
    summary = engine.motion_summary(eng.tables, moments, measure=measure,
                                    msi_channel=msi_channel)  # fmt: skip
    out = dict(got)
    out["hs"] = spectra.hs_total(got["hs_sea"], got["hs_swell"])
    out["speed_through_water"] = np.broadcast_to(stw, shape)
    for k, v in summary.items():
        out[k] = v.reshape(shape)
    out["rao_clamped"] = clamped.reshape(shape)
    out["state_unknown"] = states.unknown().reshape(shape)
    return out


def _dose(weighted_rms, phase, tau):
    """MSDV accumulated from the start of each transit phase; NaN during the operation and,
    within a transit, from its first unknown state on (a dose with a gap is not known)."""
    phase = np.broadcast_to(phase, weighted_rms.shape)
    tau = np.broadcast_to(tau, weighted_rms.shape)
    dt = np.diff(tau, axis=-1, prepend=tau[..., :1])
    transit = (phase == 0) | (phase == 2)
    missing = np.isnan(weighted_rms) & transit
    cum = np.cumsum(np.where(transit, np.nan_to_num(weighted_rms) ** 2 * dt, 0.0), axis=-1)
    gaps = np.cumsum(missing, axis=-1)
    steps = np.arange(phase.shape[-1])
    change = np.diff(phase, axis=-1, prepend=-9) != 0
    start = np.maximum.accumulate(np.where(change, steps, 0), axis=-1)
    before = start - 1  # the last step of the previous phase
    base = np.where(before >= 0, np.take_along_axis(cum, np.maximum(before, 0), axis=-1), 0.0)
    gap_base = np.where(before >= 0, np.take_along_axis(gaps, np.maximum(before, 0), axis=-1), 0)
    dose = np.sqrt(np.clip(cum - base, 0.0, None))
    return np.where(transit & (gaps == gap_base), dose, np.nan)


def simulate_trips(met, bathymetry, eng, *, route_out: Route, route_in: Route, departures,
                   operation_s, time_step_s=60.0, landings=(180.0,), measure="mean_abs",
                   msi_channel="heave", spreading=None, scenario_text="", progress=None):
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
    measure, msi_channel, spreading :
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
                          msi_channel=msi_channel, spreading=spreading, progress=progress)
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
                                     msi_channel=msi_channel, spreading=spreading)
            m = np.nanmax(np.where(alt[j]["state_unknown"], np.inf, alt[j]["bow"]), axis=-1)
            better = m < best
            chosen = np.where(better, j, chosen)
            best = np.where(better, m, best)
        for j, r in alt.items():
            pick = (chosen == j)[..., None]
            for k, v in r.items():
                full = res[k][..., site]
                res[k][..., site] = np.where(pick, v, full)
    dims = ("trip", "step")
    lead = res["bow"].shape[:-2]
    ldims = ("member",) * len(lead)
    tau = np.broadcast_to(tl.tau, (dep.size, tl.n_step))
    phase = np.broadcast_to(tl.phase, (dep.size, tl.n_step)).astype(np.int8)
    tau_ns = (tau * 1e9).round().astype("timedelta64[ns]")
    course = np.broadcast_to(tl.course, tau.shape).copy()
    if len(headings) > 1:
        hsel = np.asarray(headings)[chosen]
        course = np.where(site, hsel[..., None], np.broadcast_to(course, (*hsel.shape, tl.n_step)))
    data = {
        "time": (dims, dep[:, None] + tau_ns),
        "phase": (dims, phase),
        "lon": (dims, np.broadcast_to(tl.lon, tau.shape)),
        "lat": (dims, np.broadcast_to(tl.lat, tau.shape)),
        "course": (ldims + dims if course.ndim > 2 else dims, course),
        "speed_over_ground": (dims, np.broadcast_to(tl.speed, tau.shape)),
        "landing": ((*ldims, "trip"), np.asarray(landings)[chosen]),
    }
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
                "step": np.arange(tl.n_step)},
        attrs={
            "owm_panel_schema": "trips/1",
            "owm_panel_version": __version__,
            "engine": eng.name,
            "msi_measure": measure,
            "msi_channel": msi_channel,
            "time_step_s": float(time_step_s),
            "operation_s": float(operation_s),
            "sail_out_s": route_out.duration,
            "sail_in_s": route_in.duration,
            "scenario": scenario_text,
        },
    )
    set_attributes(ds)
    ds["msi_out_of_range"].attrs["note"] = (
        "mean encounter frequency outside 0.083–0.7 Hz, the O'Hanlon & McCauley fit's range")
    ds["rao_clamped"].attrs["long_name"] = "state outside the RAO table (clamped to its edge)"
    ds["state_unknown"].attrs["long_name"] = "state could not be computed (no data)"
    return ds
