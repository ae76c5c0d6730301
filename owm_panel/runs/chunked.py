"""The chunked runner: :func:`run_chunked` checks every input, keeps a folder of part files
(resumable) and writes the results file atomically, serially or on a cluster."""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path

import dask
import numpy as np

from .. import __version__, files, metocean
from ..errors import InputError, NoSpaceError
from ..scenario import Scenario
from .assembly import Assembly
from .chunk import (
    Job,
    chunk_period,
    make_engines,
    open_inputs,
    rao_table_ranges,
    read_raos,
    read_slab,
    run_chunk,
    store_part,
    warning_lines,
)
from .distributed import (
    Placement,
    engines_soon,
    release_engines,
    resolve,
    run_distributed,
    workers_open_files,
)
from .layout import farm_sites, site_scenarios, vessel_scenarios
from .output import check_out, clean_temporaries, input_files, output_lock

#: Format of the folder of parts (a change makes older parts unusable for ``resume``).
PARTS_FORMAT = "owm_panel-parts/3"


def _parts_dir(out: Path) -> Path:
    return out.parent / f".{out.name}.parts"


def _fingerprint(scenario: Scenario, *, chunk_days, window_grid, keep_steps) -> dict:
    keys = [list(k) for k in files.files_key(input_files(scenario))]
    text = scenario.to_toml()
    digest = hashlib.sha256(json.dumps([text, keys]).encode()).hexdigest()[:24]
    return {"format": PARTS_FORMAT, "owm_panel_version": __version__, "scenario": digest,
            "chunk_days": int(chunk_days), "window_grid": bool(window_grid),
            "keep_steps": bool(keep_steps)}


def _prepare_parts(parts: Path, fingerprint: dict, *, resume: bool, out: Path,
                   notices: list[str]) -> set[int]:
    """Create (or, resuming, check) the folder of parts; the indices of completed parts (a part
    that cannot be read is removed, to be computed again, and said in ``notices``)."""
    manifest = parts / "manifest.json"
    if parts.exists():
        if not resume:
            raise InputError(
                f"output '{out}': an interrupted run left its completed chunks in '{parts}'; "
                "expected --resume to continue it (or delete that folder to start again)")
        try:
            found = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            found = None
        if found != fingerprint:
            diff = ("no readable manifest" if found is None else ", ".join(
                f"{k} {found.get(k)!r} → {v!r}" for k, v in fingerprint.items()
                if found.get(k) != v))
            raise InputError(
                f"output '{out}': the chunks in '{parts}' were made by another run ({diff}); "
                "expected the same scenario, input files and chunk size to resume (or delete "
                "that folder to start again)")
        done = set()
        for p in sorted(parts.glob("chunk-*.nc")):
            why = part_problem(p)
            if why is None:
                done.add(int(p.stem.split("-")[1]))
                continue
            p.unlink(missing_ok=True)
            notices.append(f"part '{p.name}' of the interrupted run cannot be read ({why}); "
                           "its chunk was computed again")
        return done
    parts.mkdir(parents=True)
    files.write_text(manifest, json.dumps(fingerprint, indent=1))
    return set()


def part_problem(path: Path) -> str | None:
    """Why a part file cannot be read back (truncated, corrupt), or ``None``."""
    import xarray as xr

    from .. import netcdf

    try:
        metocean.probe_netcdf(path, kind="part")
        with xr.open_dataset(path, decode_timedelta=False, lock=netcdf.LOCK) as ds:
            ds[["feasible", "unknown"]].load()
    except Exception as exc:  # any failure to read it back: computed again
        return str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
    return None


def _chunks(scenario: Scenario, chunk_days: int, *, keep_steps: bool) -> list[Job]:
    from .units import unit_jobs  # chunks of days × groups of a farm's sites

    return unit_jobs(scenario, chunk_days, keep_steps=keep_steps)


def run_chunked(scenario: Scenario, *, out, chunk_days=30, resume=False, client=None,
                progress: Callable[[int, int], None] | None = None, window_grid=True,
                keep_steps=True, shared_files=None,
                notes: Callable[[str], None] | None = None, overwrite=True) -> Path:
    """Simulate a scenario chunk by chunk and write its results file, atomically.

    Parameters
    ----------
    scenario : Scenario
        The plan; its metocean files are opened lazily.
    out : str or path-like
        Results file (NetCDF, the layout of :meth:`Results.save`; ``site``/``vessel`` dims for
        farms and fleets). Parts are kept in ``.<name>.parts/`` beside it until it is complete.
    chunk_days : int
        Days of departures per chunk (memory ∝ chunk size, not the hindcast length).
    resume : bool
        Reuse the completed chunks of an interrupted run of the same scenario, input files and
        chunk size. Without it, a folder of parts left by an interrupted run is an error.
    client : distributed.Client or concurrent.futures.Future, optional
        Run the chunks on this Dask cluster (results identical to the serial run); a future of
        the client (a cluster starting in a thread, :func:`start_local_cluster`) is waited for
        only once the engines are built, while the metocean files open.
    progress : callable, optional
        ``progress(done, total)`` in units (chunks of days, each split into groups of a
        farm's sites with per-step results).
    window_grid : bool
        Also compute the Figure-10 grid (group ``windows``).
    keep_steps : bool
        Keep the per-step trip variables (dims ``trip × step``); ``False`` keeps the per-trip
        evaluation only (a 30-year hindcast has ~10⁸ steps: GBs of per-step data).
    shared_files : bool, optional
        With a client: the workers see this machine's files (the metocean files and the
        folder of ``out``), so they read their own slabs and write their own parts. Default:
        ``True`` when every worker runs on this machine, else this process reads and writes;
        always ``False`` on workers of several threads (netCDF-C and HDF5 are not
        thread-safe: ``True`` is an error there).
    notes : callable, optional
        ``notes(line)`` once per warning about states not judged as usual, after ``out`` is
        written: unknown trips and states clamped to the edge of the RAO table, in the words of
        :func:`owm_panel.windows.data_notes` (counted over every chunk, vessel and site, also
        with ``keep_steps=False``); first, a line per part of an interrupted run that could
        not be read back and was computed again.
    overwrite : bool
        Whether an existing owm_panel results file at ``out`` may be replaced (a file of any
        other kind, or an input of the run, never is: :func:`check_out`).

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    out = Path(out)
    # before any computation, not after an hour of it
    check_out(out, inputs=input_files(scenario), overwrite=overwrite)
    if not (isinstance(chunk_days, int | np.integer) and chunk_days >= 1):
        raise InputError(f"chunk_days = {chunk_days!r}; expected a whole number of days ≥ 1")
    scenario.validate(source=scenario.title)
    if scenario.ensemble_members:
        raise InputError(f"scenario '{scenario.title}': engine ensemble_members = "
                         f"{scenario.ensemble_members}; expected 0 for a chunked run (run "
                         "ensembles of a forecast without --chunk-days)")
    units = [(vname, site_scenarios(vsc)) for vname, vsc in vessel_scenarios(scenario)]
    for _, sites in units:
        for sname, sc in sites:
            if sname:
                sc.validate(source=f"{scenario.title}, site {sname}")

    # the crash guard of every input file in one child process, in the order they are opened
    # (RAOs, metocean, bathymetry): each reader waits for its own file's result only, and
    # raises, where it opens its file, from it
    metocean.probe_many([*(sites[0][1].path(sites[0][1].vessel) for _, sites in units),
                          *(scenario.path(p) for p in scenario.metocean),
                          *([scenario.path(scenario.bathymetry)] if scenario.bathymetry
                            else [])])
    # the RAO tables first: on a cluster their engines are built and sent to the workers
    # in a thread while this one opens the metocean files; an error
    # reading or building them is raised where it always was, after the metocean checks
    try:
        raos = read_raos(units)
    except Exception as exc:  # any reader error: raised below
        raos = exc
    engines = (engines_soon(client, units, raos)
               if client is not None and not isinstance(raos, Exception) else None)
    placement = None
    try:
        # A cluster already up whose workers see these files reads them (each file's reading
        # and valid times, in parallel: most of the cost of opening them) as this process's probe
        # clears their headers, and each worker opens the dataset from them; this process
        # checks its coordinates and raises its errors: the same dataset, the same errors.
        if client is not None and (not isinstance(client, Future) or client.done()):
            ready = resolve(client)
            if workers_open_files(ready, shared_files):
                placement = Placement(ready, len(_chunks(scenario, int(chunk_days),
                                                         keep_steps=bool(keep_steps))))
        with output_lock(out):  # a second run on the same output is told so
            return _run_checked(scenario, units, raos, engines, out=out,
                                chunk_days=int(chunk_days), resume=resume, client=client,
                                progress=progress, window_grid=window_grid,
                                keep_steps=keep_steps, shared_files=shared_files, notes=notes,
                                placement=placement)
    finally:
        if placement is not None:
            placement.release()
        if engines is not None and client is not None:
            release_engines(client, engines)


def _run_checked(scenario: Scenario, units, raos, engines, *, out, chunk_days, resume,
                 client, progress, window_grid, keep_steps, shared_files, notes,
                 placement) -> Path:
    """:func:`run_chunked` once the RAO tables are read (``raos``: by vessel, or the error
    reading them, raised after the metocean checks); ``engines`` is the future of
    :func:`engines_soon` on a cluster, else ``None`` (built here); ``placement``: the
    :class:`Placement` whose workers read the metocean files, else ``None`` (read here)."""
    # dask blocks of at least a month: small chunks of days must not mean tiny blocks
    with dask.config.set(scheduler="threads"):  # the checks of the files: here, not on workers
        met, bathy = open_inputs(scenario, chunk_hours=24 * max(chunk_days + 2, 31),
                                 placement=placement)
    # land or no depth on any track: refused up front, as owm_panel.scenario.run does
    for _, sites in units[:1]:
        for sname, sc in sites:
            out_r, back_r = sc.routes()
            where = f"scenario '{scenario.title}'" + (f", site {sname}" if sname else "")
            for key, route in (("route.out", out_r), ("route.back", back_r)):
                if key == "route.back" and not sc.route_back:
                    continue  # the same track as the way out
                metocean.check_route_over_water(bathy, route, label=f"{where}: '{key}'")
    deps = scenario.departures()
    metocean.check_period(met, np.datetime64(deps[0]), np.datetime64(deps[-1])
                          + np.timedelta64(int(scenario.max_time_at_sea_hours * 3600), "s"))
    if isinstance(raos, Exception):
        raise raos
    rao_ranges = {vname: rao_table_ranges(rao) for vname, rao in raos.items()}
    if engines is None:
        engines, scattered = make_engines(units, raos), None
    else:
        engines, scattered = engines.result()  # on the workers already, or on their way
    # only now, every input checked: the folder of parts (a user error above leaves none)
    fingerprint = _fingerprint(scenario, chunk_days=chunk_days, window_grid=window_grid,
                               keep_steps=keep_steps)
    parts = _parts_dir(out)
    clean_temporaries(out, parts)  # an interrupted run's: the lock is ours
    notices: list[str] = []
    done = _prepare_parts(parts, fingerprint, resume=resume, out=out, notices=notices)
    jobs = _chunks(scenario, chunk_days, keep_steps=bool(keep_steps))
    todo = [j for j in jobs if j.index not in done]
    options = {"scenario_text": scenario.to_toml(), "window_grid": bool(window_grid),
               "keep_steps": bool(keep_steps), "rao_ranges": rao_ranges,
               "site_positions": {s.name: (s.lon, s.lat) for s in farm_sites(scenario) or []}}
    count = len(jobs) - len(todo)
    if progress is not None:
        progress(count, len(jobs))

    assembly = Assembly(out, [parts / f"chunk-{j.index:05d}.nc" for j in jobs],
                         window_grid=window_grid, jobs=jobs)
    finished = set(done)

    def stored(index, result=None):
        finished.add(index)
        assembly.advance(finished, index=index, result=result)

    try:
        assembly.advance(finished)
        if client is None:
            for job in todo:
                slab = read_slab(met, *chunk_period(scenario, job))
                result = run_chunk(job, units, slab, bathy, engines, **options)
                store_part(parts, job.index, result)
                stored(job.index, result)
                count += 1
                if progress is not None:
                    progress(count, len(jobs))
        else:
            client = resolve(client)
            # the workers that opened the metocean dataset read their slabs from it (this
            # process holds its coordinates only)
            shared_files = bool(placement is not None and placement.met) or workers_open_files(
                client, shared_files)
            count = run_distributed(client, todo, units, met, bathy, scattered, options, parts,
                                     placement=placement or Placement(client, len(jobs)),
                                     scenario=scenario, progress=progress, count=count,
                                     total=len(jobs), shared_files=bool(shared_files),
                                     stored=stored)
        stats = assembly.finish()
    except BaseException as exc:
        assembly.abort()
        failure = exc if isinstance(exc, NoSpaceError) else files.write_failure(exc, out)
        if isinstance(failure, NoSpaceError):
            raise NoSpaceError(f"output file '{out}': no space left on '{failure.folder}'; "
                               "expected free space (the completed chunks are kept: run again "
                               "with --resume once there is room)", folder=failure.folder
                               ) from None
        raise
    shutil.rmtree(parts, ignore_errors=True)
    if notes is not None:
        for line in notices:
            notes(line)
        for line in warning_lines(stats, rao_ranges, farm=units[0][1][0][0] != "",
                           fleet=units[0][0] != ""):
            notes(line)
    return out
