"""One chunk of a long run: its inputs (the lazily opened metocean dataset and its slab), its
simulation for every (vessel, site), its part file, and the warnings it counts."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import dask
import dask.array
import numpy as np
import pandas as pd
import xarray as xr

from .. import metocean, netcdf, vessel, windows
from ..scenario import Scenario, make_engine, scenario_bathymetry, simulate, write_groups
from .layout import copy_scenario


def open_inputs(scenario: Scenario, *, chunk_hours=24 * 31, placement=None):
    """Metocean opened lazily (dask, ``chunk_hours`` per block, fused for slab reads:
    :func:`fused`), bathymetry loaded.

    ``placement``: a :class:`Placement` whose workers read the metocean files and open the
    dataset themselves (:meth:`Placement.open_met`); the metocean dataset returned is then
    theirs without its data variables (this process only checks it), unless it was opened
    here.

    Returns
    -------
    (xarray.Dataset, xarray.Dataset)
        Standard metocean dataset (dask-backed) and bathymetry.
    """
    paths = [scenario.path(p) for p in scenario.metocean]
    chunks = {"time": int(chunk_hours)}
    fill = getattr(scenario, "fill", None) or None
    met = (open_met(paths, chunks=chunks, fill=fill) if placement is None or fill
           else placement.open_met(paths, chunks=chunks))
    bathy = scenario_bathymetry(scenario).load()
    return met, bathy


def open_met(paths: list[Path], *, chunks: dict, map_files=None, fill=None) -> xr.Dataset:
    """The metocean part of :func:`open_inputs` (also run on workers, :func:`worker_met`)."""
    return fused(metocean.open_metocean(paths if len(paths) > 1 else paths[0], chunks=chunks,
                                         map_files=map_files, fill=fill))


def fused(met: xr.Dataset) -> xr.Dataset:
    """``met`` with one fused graph layer per variable instead of ~10 per file: selecting a
    chunk's slab then costs O(blocks), not O(files × layers). Variable by variable, as culling
    costs layers × keys."""
    met = met.copy()
    for var in met.data_vars.values():
        if isinstance(var.data, dask.array.Array):
            (var.variable.data,) = dask.optimize(var.data)
    return met


def read_slab(met: xr.Dataset, t0, t1) -> xr.Dataset:
    """The metocean times bracketing [t0, t1] (one record beyond each end), loaded."""
    times = met["time"].values
    lo = max(int(np.searchsorted(times, t0, side="right")) - 2, 0)
    hi = min(int(np.searchsorted(times, t1, side="left")) + 2, times.size)
    # read here, in this process: with a distributed client as dask's default scheduler the
    # read would go to the workers, which need not see the files (synchronously: less CPU
    # than a thread pool for these few blocks, whose reads take a lock anyway)
    slab = met.isel(time=slice(lo, hi)).load(scheduler="sync")
    metocean.check_values(slab)  # impossible values refused as the plain run refuses them
    return slab


@dataclass
class Job:
    """One unit of a run (:mod:`.units`): the departures of ``first_day``…``last_day`` (their
    first trip number ``trip_offset``) at the farm's sites ``sites`` = (first, end) (``None``:
    every site, or no farm); ``index``: its part file's number."""

    index: int
    first_day: np.datetime64
    last_day: np.datetime64
    trip_offset: int
    sites: tuple[int, int] | None = None


def _simulate(sc: Scenario, met, bathy, eng, departures, *, scenario_text, window_grid):
    """:func:`owm_panel.scenario.simulate` for one site and vessel: (evaluated trips, grid)."""
    res = simulate(sc, met, bathy, eng, departures=departures, scenario_text=scenario_text,
                   window_grid=window_grid)
    return res.trips, res.grid


def pad_steps(ds: xr.Dataset, n_step: int) -> xr.Dataset:
    """Extend ``step`` to ``n_step``: phase −1 (not at sea), NaT, NaN, False after the return."""
    if "step" not in ds.dims or ds.sizes["step"] == n_step:
        return ds
    fill = {}
    for k, v in ds.data_vars.items():
        if "step" not in v.dims:
            continue
        if k == "phase":
            fill[k] = -1
        elif v.dtype == bool:
            fill[k] = False
        elif v.attrs.get("owm_panel_dtype") == "bool":  # a flag read back from a part (int8)
            fill[k] = np.int8(0)
        elif np.issubdtype(v.dtype, np.datetime64):
            fill[k] = np.datetime64("NaT")
        else:
            fill[k] = np.nan
    return ds.reindex(step=np.arange(n_step), fill_value=fill)


def stack_parts(parts: list[tuple[str, xr.Dataset]], dim: str) -> xr.Dataset:
    if len(parts) == 1 and parts[0][0] == "":
        return parts[0][1]
    n = max(p.sizes.get("step", 0) for _, p in parts)
    dss = [pad_steps(p, n) if "step" in p.dims else p for _, p in parts]
    # every variable gains the dim (even one equal for all sites: the layout stays regular)
    out = xr.concat(dss, dim=dim, data_vars="all", coords="minimal", compat="override",
                    combine_attrs="drop_conflicts", join="exact")
    return out.assign_coords({dim: [name for name, _ in parts]})


def _site_coords(ds: xr.Dataset, positions) -> xr.Dataset:
    """Add the turbines' positions along ``site``: ``site_lon``, ``site_lat`` [°E, °N]."""
    if "site" not in ds.dims or not positions:
        return ds
    names = [str(n) for n in ds["site"].values]
    return ds.assign_coords(
        site_lon=("site", [positions[n][0] for n in names],
                  {"long_name": "longitude of the site (turbine)", "units": "degrees_east"}),
        site_lat=("site", [positions[n][1] for n in names],
                  {"long_name": "latitude of the site (turbine)", "units": "degrees_north"}))


def run_chunk(job: Job, units, met, bathy, engines, *, scenario_text, window_grid,
               keep_steps, rao_ranges=None, site_positions=None):
    """Simulate every (vessel, site) of one unit (the sites ``job.sites`` of one chunk);
    return (trips, grid) of the unit, the trips' attribute :data:`NOTES_ATTR` holding what
    the run's warnings count (:func:`note_stats` per vessel and site, as JSON)."""
    by_vessel = []
    grids_v = []
    stats = []
    site_attrs: dict[str, list] = {"trips": [], "grid": []}
    for vname, sites in units:
        eng = engines[vname]
        if job.sites is not None:
            sites = sites[slice(*job.sites)]
        per_site, grid_site = [], []
        for sname, sc in sites:
            chunk_sc = copy_scenario(sc, start=pd.Timestamp(job.first_day).date(),
                             end=pd.Timestamp(job.last_day).date())
            trips, grid = _simulate(chunk_sc, met, bathy, eng, chunk_sc.departures(),
                                    scenario_text=scenario_text, window_grid=window_grid)
            # counted here, where every step is still there (also for --trips-only)
            stats.append(note_stats(trips, (rao_ranges or {}).get(vname), site=sname,
                                     vessel=vname))
            if not keep_steps:
                trips = trips.drop_dims("step")
            per_site.append((sname, trips))
            grid_site.append((sname, grid))
        site_attrs["trips"].append([vname, [dict(t.attrs) for _, t in per_site]])
        site_attrs["grid"].append([vname, [dict(g.attrs) for _, g in grid_site if g is not None]])
        by_vessel.append((vname, _site_coords(stack_parts(per_site, "site"), site_positions)))
        if window_grid:
            grids_v.append((vname, _site_coords(stack_parts(grid_site, "site"), site_positions)))
    trips = stack_parts(by_vessel, "vessel")
    trips = trips.assign_coords(trip=trips["trip"].values + job.trip_offset)
    trips.attrs[NOTES_ATTR] = json.dumps(stats)
    trips.attrs[SITE_ATTRS] = json.dumps(site_attrs["trips"], default=_plain)
    grid = stack_parts(grids_v, "vessel") if window_grid else None
    if grid is not None:
        grid.attrs[SITE_ATTRS] = json.dumps(site_attrs["grid"], default=_plain)
    return trips, grid


def _plain(value):
    """A numpy attribute as Python numbers (for JSON)."""
    return value.tolist()


#: Attribute of a part file holding the attributes of each of its sites, by vessel (as
#: JSON): those of the whole farm are combined from every site (:func:`combined_attrs`).
SITE_ATTRS = "owm_panel_site_attrs"


def combined_attrs(by_vessel: list) -> dict:
    """The attributes of a farm's results from those of its sites (:data:`SITE_ATTRS`,
    ``[[vessel, [attrs of each site]], ...]``): as :func:`stack_parts` combines them (sites,
    then vessels), an attribute kept where every site (vessel) having it has the same value."""
    return _drop_conflicts([_drop_conflicts(sites) for _, sites in by_vessel])


def _drop_conflicts(attrs_list: list[dict]) -> dict:
    """xarray's ``combine_attrs="drop_conflicts"``: the attributes, those of different values
    dropped."""
    result: dict = {}
    dropped: set = set()
    for attrs in attrs_list:
        result.update({k: v for k, v in attrs.items() if k not in result and k not in dropped})
        result = {k: v for k, v in result.items() if k not in attrs or attrs[k] == v}
        dropped |= {k for k in attrs if k not in result}
    return result


#: Attribute of a part file holding its :func:`note_stats` (never in the assembled output).
NOTES_ATTR = "owm_panel_note_stats"


_CAUSES = (("depth", "depth", "depth", "m"),
           ("speed", "speed_through_water", "speed through the water", "m/s"))


def rao_table_ranges(rao: xr.Dataset) -> dict:
    """The depth and speed ranges of an RAO table, as :func:`windows.data_notes` reads them."""
    return {"depth": (float(rao["depth"].min()), float(rao["depth"].max())),
            "speed": (float(rao["speed"].min()), float(rao["speed"].max()))}


def note_stats(trips: xr.Dataset, ranges, *, site: str, vessel: str) -> dict:
    """What :func:`owm_panel.windows.data_notes` counts, for the trips of one vessel at one
    site over one chunk, as numbers that add up over chunks (JSON-able).

    Returns
    -------
    dict
        ``trips`` and ``unknown`` counts; ``first``: the first unknown trip as [departure (ns
        since 1970), the words of ``data_notes`` after its time stamp, site, vessel] or None;
        ``at_sea`` and ``clamped`` state counts; ``causes``: per ``depth``/``speed``, [states,
        lowest, highest value] outside the RAO table.
    """
    unknown = np.asarray(trips["unknown"].values, dtype=bool)
    out = {"trips": int(unknown.size), "unknown": int(unknown.sum()), "first": None,
           "at_sea": 0, "clamped": 0, "causes": {}, "vessel": vessel}
    if unknown.any():
        k = int(np.flatnonzero(unknown)[0])
        departure = np.datetime64(trips["departure"].values[k], "ns").astype(np.int64)
        why = f": {windows.unknown_words(trips, k)}" if "unknown_phase" in trips else ""
        out["first"] = [int(departure), why, site, vessel]
    if "depth_limited" in trips and "phase" in trips:
        out["depth_limited"] = _depth_limited_stats(trips)
    if "rao_clamped" in trips and "phase" in trips:
        clamped = np.asarray(trips["rao_clamped"].values, dtype=bool)
        at_sea = np.broadcast_to((trips["phase"] >= 0).values, clamped.shape)
        hit = clamped & at_sea
        out["at_sea"], out["clamped"] = int(at_sea.sum()), int(hit.sum())
        phase = np.broadcast_to(trips["phase"].values, clamped.shape)
        out["phases"] = {str(p): int(np.count_nonzero(hit & (phase == p))) for p in (0, 1, 2)}
        if hit.any() and ranges is not None:
            for key, variable, _, _ in _CAUSES:
                value = np.asarray(trips[variable].values, dtype=float)
                lo, hi = ranges[key]
                outside = hit & ((value < lo) | (value > hi))
                if outside.any():
                    seen = value[outside]
                    out["causes"][key] = [int(outside.sum()), float(seen.min()),
                                          float(seen.max())]
    return out


def _depth_limited_stats(trips: xr.Dataset) -> dict:
    """States at sea and states whose Hs was limited by the depth, per phase, and the first
    of them as [departure (ns since 1970), step, lat, lon, depth] (None if none): what
    :func:`owm_panel.windows.explain.depth_limited_notes` counts, for one unit."""
    limited = np.asarray(trips["depth_limited"].values, dtype=bool)
    phase = np.broadcast_to(trips["phase"].values, limited.shape)
    hit = limited & (phase >= 0)
    out = {"at_sea": int(np.count_nonzero(phase >= 0)), "first": None,
           "phases": {str(p): int(np.count_nonzero(hit & (phase == p))) for p in (0, 1, 2)}}
    if hit.any():
        k = np.unravel_index(int(np.argmax(hit)), hit.shape)  # (trip, step): the earliest
        departure = np.datetime64(trips["departure"].values[k[0]], "ns").astype(np.int64)
        out["first"] = [int(departure), int(k[1]), *(
            float(np.broadcast_to(trips[v].values, hit.shape)[k]) if v in trips.variables
            else float("nan") for v in ("lat", "lon", "depth"))]
    return out


def _depth_limited_line(stats: list[dict]) -> list[str]:
    """The single run's depth-limited warning from the stats of every unit (the first
    limited state: the earliest in time; for a farm, of any site)."""
    limited = [s["depth_limited"] for s in stats if "depth_limited" in s]
    by_phase = {p: sum(d["phases"][str(p)] for d in limited) for p in (0, 1, 2)}
    if not sum(by_phase.values()):
        return []
    first = min((d["first"] for d in limited if d["first"] is not None),
                key=lambda f: (f[0], f[1]))
    where = None if any(np.isnan(first[2:])) else tuple(first[2:])
    return [windows.depth_limited_line(sum(by_phase.values()),
                                       sum(d["at_sea"] for d in limited), by_phase, where)]


def warning_lines(stats: list[dict], rao_ranges: dict, *, farm: bool, fleet: bool) -> list[str]:
    """The warnings of :func:`owm_panel.windows.data_notes` from the stats of every chunk,
    vessel and site (the same lines for a single site and vessel; for farms and fleets the
    first unknown trip names its site and vessel, and causes of a fleet their vessel)."""
    notes = []
    total = sum(s["trips"] for s in stats)
    unknown = sum(s["unknown"] for s in stats)
    if unknown:
        firsts = [s["first"] for s in stats if s["first"] is not None]
        departure, why, site, vname = min(firsts, key=lambda f: f[0])  # stable: unit order
        stamp = np.datetime_as_string(np.datetime64(departure, "ns").astype("datetime64[m]"),
                                      unit="m").replace("T", " ")
        where = ", ".join(([f"site {site}"] if farm else [])
                          + ([f"vessel {vname}"] if fleet else []))
        where = f" ({where})" if where else ""
        notes.append(f"{unknown} of {total} trips unknown (no data; never counted feasible), "
                     f"first {stamp}{where}{why}")
    notes += _depth_limited_line(stats)  # where the single run's data_notes puts it
    hit = sum(s["clamped"] for s in stats)
    at_sea = sum(s["at_sea"] for s in stats)
    if hit:
        causes = []
        for vname, ranges in rao_ranges.items():
            for key, _, name, unit in _CAUSES:
                found = [s["causes"][key] for s in stats
                         if s["vessel"] == vname and key in s["causes"]]
                if not found:
                    continue
                lo, hi = ranges[key]
                count = sum(f[0] for f in found)
                seen_lo, seen_hi = min(f[1] for f in found), max(f[2] for f in found)
                causes.append(f"{f'vessel {vname}: ' if fleet else ''}{name} {seen_lo:.2f}–"
                              f"{seen_hi:.2f} {unit}, table {lo:.2f}–{hi:.2f} {unit}: "
                              f"{count} states")
        causes.append(windows.phase_words({int(p): sum(s.get("phases", {}).get(p, 0)
                                                        for s in stats) for p in "012"}))
        share = 100.0 * hit / max(at_sea, 1)
        why = f" ({'; '.join(causes)})" if causes else ""
        notes.append(f"{hit} of {at_sea} states at sea ({share:.0f} %) lie outside the RAO "
                     f"table{why} and were clamped to its edge (rao_clamped)")
    return notes


def store_part(parts: Path, index: int, result):
    """Write one chunk's (trips, grid) as its part file (atomically)."""
    trips, grid = result
    groups = {"/": trips}
    if grid is not None:
        groups["windows"] = grid
    # a local file lock: under a distributed client xarray would take a cluster-wide lock per
    # variable (a round trip to the scheduler each)
    with dask.config.set(scheduler="threads"), netcdf.LOCK:  # values in memory: the one lock
        write_groups(parts / f"chunk-{index:05d}.nc", groups)


def chunk_task(job, units, met, bathy, engines, options):
    """Entry point of a distributed task (top level, so that it pickles by reference)."""
    return job.index, run_chunk(job, units, met, bathy, engines, **options)


def chunk_task_files(job, units, met, bathy, engines, options, period, parts):
    """A task on a worker that sees the client's files: it reads its own slab of the (lazy)
    metocean dataset and writes its own part; the result goes back too (a few hundred kB),
    so that the client joins it without reading the part again. Only on workers of one
    thread (:func:`workers_open_files`).

    ``met`` may be the dataset this worker opened itself (:func:`worker_met`), or the error
    opening it there (the client's own open of the same files raised none: raised here)."""
    if isinstance(met, Exception):
        raise met
    slab = read_slab(met, *period)
    result = run_chunk(job, units, slab, bathy, engines, **options)
    store_part(parts, job.index, result)
    return job.index, result


def chunk_period(scenario: Scenario, job: Job):
    """The times a chunk's trips and window grid may need (its days plus two)."""
    return job.first_day, job.last_day + np.timedelta64(2, "D")


def read_raos(units) -> dict:
    """The RAO table of every vessel (``units``' first site's scenario names its file)."""
    return {vname: vessel.read_rao(sites[0][1].path(sites[0][1].vessel))
            for vname, sites in units}


def make_engines(units, raos) -> dict:
    """The response engine of every vessel (its RAO tables, and moment tables if cached)."""
    return {vname: make_engine(sites[0][1], raos[vname]) for vname, sites in units}
