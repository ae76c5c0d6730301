"""The ``owm-panel`` command line: run a scenario, print windows, rebuild the sample data.

Parse → call the library → print or write; no physics here. A user error (an
:class:`~owm_panel.errors.OwmError`) ends with exit code 2 and its one-line reason, never a
traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .errors import OwmError

SAMPLE_DIR = Path(__file__).resolve().parent.parent / "sample_data"
DEFAULT_SCENARIO = SAMPLE_DIR / "horns_rev3_forecast.toml"


class _Progress:
    """tqdm bar shown only for work that lasts more than a second (the ``progress(done, total)``
    callback shared with the app)."""

    def __init__(self, desc, *, enabled=True):
        self.desc, self.enabled, self.bar, self.t0 = desc, enabled, None, time.perf_counter()

    def __call__(self, done, total):
        if not self.enabled:
            return
        if self.bar is None:
            if time.perf_counter() - self.t0 < 1.0 and done < total:
                return
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=self.desc, leave=False, file=sys.stderr)
        self.bar.total = total
        self.bar.n = done
        self.bar.refresh()

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _checked_out(args, sc, *, suffix=""):
    """``args.out`` as a path (``newdir/``: a file named after the scenario in it), checked
    against the rules of an output (:func:`owm_panel.runs.check_out`) before any work."""
    from . import runs

    if not args.out:
        return None
    out = runs.out_path(args.out, default_name=f"{Path(args.scenario).stem}{suffix}.nc")
    runs.check_out(out, inputs=runs.input_files(sc, args.scenario), overwrite=args.overwrite)
    return out


def _check_memory(args, sc, *, chunk_days=None, keep_steps=True, long_runs=True):
    """Refuse a run whose estimated peak memory is above the limit (``--memory-limit`` GB, or
    a fraction of the memory available), before any work."""
    from . import sizing

    limit = None
    if args.memory_limit is not None:
        _check_number("--memory-limit", args.memory_limit, 0.0, 1e6, "a limit in GB > 0")
        limit = args.memory_limit * 2**30
    return sizing.check_memory(sc, limit_bytes=limit, chunk_days=chunk_days,
                               keep_steps=keep_steps, label=args.scenario,
                               long_runs=long_runs)


def _cmd_run(args):
    import contextlib

    from . import local_time, runs, windows
    from .scenario import Scenario, load_inputs, run, stage_only

    sc = Scenario.from_toml(args.scenario)
    if args.engine:
        sc.engine = args.engine
    if args.chunk_days is not None and args.chunk_days < 1:
        raise OwmError(f"--chunk-days {args.chunk_days}; expected a whole number of days ≥ 1")
    if args.bow_statistic:
        sc.bow_statistic = args.bow_statistic
    # farms and fleets (site/vessel dims) and long runs go through owm_panel.runs
    if (args.dask or args.chunk_days or args.resume or args.trips_only or sc.farm_layout
            or sc.vessels):
        return _cmd_run_chunked(args, sc)
    out = _checked_out(args, sc)  # before the run, not after an hour of it
    _check_memory(args, sc)
    prog = _Progress("sea states", enabled=not args.quiet)  # the engine counts states
    t0 = time.perf_counter()
    lock = runs.output_lock(out) if out is not None else contextlib.nullcontext()
    with lock:  # a second run on the same output is told so
        try:
            res = run(sc, progress=stage_only("trips", prog))
        finally:
            prog.close()
        path = res.save(out) if out is not None else None
    elapsed = time.perf_counter() - t0
    table = windows.daily_table(res.trips)
    print(f"{sc.title}: {res.trips.sizes['trip']} trips, engine {sc.engine}, "
          f"{elapsed:.1f} s")
    print(table.to_string())
    print(local_time.zone_note(sc))
    if path is not None:
        print(f"results written to {path}")
    # unknown trips and clamped states are judged apart: say so (docs/missing_data.md)
    rao = load_inputs(sc)[2] if sc.vessel else None
    for note in windows.data_notes(res.trips, rao=rao):
        print(f"owm-panel: warning: {note}", file=sys.stderr)
    return 0


def _dask_client(spec):
    """A ``distributed.Client`` for ``local``, ``local:N`` or a scheduler address, and the
    cluster to close (for ``local``: futures of both, :func:`runs.start_local_cluster`)."""
    try:
        from distributed import Client
    except ImportError:
        raise OwmError("--dask needs the 'distributed' package; expected it installed "
                       "(pip install 'owm_panel[distributed]')") from None
    if spec == "local" or spec.startswith("local:"):
        n = spec.partition(":")[2] or "2"
        if not n.isdigit() or int(n) < 1:
            raise OwmError(f"--dask {spec!r}: worker count {n!r}; expected local:N with N ≥ 1")
        from .runs import start_local_cluster

        # futures: the workers start (seconds) while the run opens its inputs
        return start_local_cluster(int(n))
    if "://" not in spec:
        raise OwmError(f"--dask {spec!r}; expected local, local:N or a scheduler address such "
                       "as tcp://host:8786")
    try:
        return Client(spec, timeout=30), None
    except OSError as exc:
        raise OwmError(f"--dask {spec!r}: cannot reach the scheduler ({exc}); expected a "
                       "running dask scheduler at that address") from None


def run_units_word(sc, *, trips_only: bool) -> str:
    """What the long run's progress bar counts: chunks of days, or, for a farm with per-step
    results, units of a chunk of days × a group of sites (:func:`owm_panel.runs.units.
    unit_jobs`)."""
    return "units (days × sites)" if sc.farm_layout and not trips_only else "chunks of days"


def _cmd_run_chunked(args, sc):
    """``run`` in chunks (``--chunk-days``, ``--resume``, ``--dask``): owm_panel.runs."""
    import numpy as np
    import xarray as xr

    from . import netcdf, runs, windows

    if not args.out:
        raise OwmError("run --chunk-days/--resume/--dask/--trips-only (and a farm or fleet "
                       "scenario) writes its results chunk by chunk; expected --out FILE")
    out = _checked_out(args, sc)  # before starting a cluster or any computation
    if sc.ensemble_members == 0:  # (an ensemble is refused by the chunked run itself)
        _check_memory(args, sc, chunk_days=args.chunk_days or 30,
                      keep_steps=not args.trips_only)
    client = cluster = None
    if args.dask:
        client, cluster = _dask_client(args.dask)
    prog = _Progress(run_units_word(sc, trips_only=args.trips_only), enabled=not args.quiet)
    notes = []
    t0 = time.perf_counter()
    try:
        path = runs.run_chunked(sc, out=out, chunk_days=args.chunk_days or 30,
                                resume=args.resume, client=client, progress=prog,
                                keep_steps=not args.trips_only, notes=notes.append,
                                overwrite=args.overwrite)
    finally:
        prog.close()
        runs.close_cluster(client, cluster)
    elapsed = time.perf_counter() - t0
    # per-trip flags only: the file may hold GBs of steps
    with xr.open_dataset(path, lock=netcdf.LOCK) as ds:
        flags = ds[["feasible", "unknown"]].load()
    flags = flags.map(lambda v: v.astype(bool))
    n = flags.sizes["trip"]
    where = f" on {args.dask}" if args.dask else ""
    print(f"{sc.title}: {n} departures, engine {sc.engine}, {elapsed:.1f} s{where}")
    if flags["feasible"].ndim == 1:
        print(windows.daily_table(flags).to_string())
    else:
        table = xr.Dataset({"feasible": flags["feasible"].sum("trip"),
                            "unknown": flags["unknown"].sum("trip")}).to_dataframe()
        table["success_rate_%"] = np.round(100 * table["feasible"] / n, 1)
        print(table.to_string())
    print(f"results written to {path}")
    # unknown trips and clamped states are judged apart: say so, as the plain run does
    for note in notes:
        print(f"owm-panel: warning: {note}", file=sys.stderr)
    return 0


def _lonlat(text):
    """``LON,LAT`` of a command-line option as two floats (argparse type)."""
    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}; expected LON,LAT in degrees, e.g. "
                                         "0.850,52.973") from None


def _cmd_new(args):
    from .scenario import write_new_scenario

    plan = write_new_scenario(args.scenario, args.metocean, port=args.port, site=args.site,
                              vessel=args.vessel, bathymetry=args.bathymetry, depth=args.depth,
                              farm=args.farm, title=args.name, speed_kn=args.speed,
                              overwrite=args.overwrite)
    for line in plan.findings:
        print(line)
    print(f"scenario written to {args.scenario}; next: owm-panel run {args.scenario}")
    return 0


def _cmd_windows(args):
    from . import windows
    from .scenario import load_results

    trips, grid = load_results(args.results)
    if grid is None:
        raise OwmError(f"results file '{args.results}' has no window grid (group 'windows')")
    # farms and fleets: one site's (or vessel's) grid, or the farm-wide grid
    for dim, chosen in (("vessel", args.vessel), ("site", args.site)):
        names = [str(v) for v in grid[dim].values] if dim in grid.dims else []
        if chosen is not None and chosen not in names:
            raise OwmError(f"windows --{dim} {chosen!r}: results file '{args.results}' has "
                           + (f"{dim}s {', '.join(names[:6])}{', …' if len(names) > 6 else ''}"
                              if names else f"no {dim} dimension")
                           + f"; expected one of its {dim}s")
        if chosen is not None:
            grid = grid.sel({dim: chosen})
    if "vessel" in grid.dims:
        raise OwmError(f"results file '{args.results}' holds a fleet; expected --vessel NAME "
                       f"(one of {', '.join(str(v) for v in grid['vessel'].values)})")
    # the departure hours only: a cell at an hour no trip leaves is no window to plan with
    grid = windows.departure_columns(grid, windows.departure_hours_of(trips))
    print(windows.format_farm_grid(grid) if "site" in grid.dims else windows.format_grid(grid))
    print(f"Columns: the departure hours {windows.departure_span(grid['hour'].values)} UTC; "
          "trips depart at no other hour.")
    note = _zone_note_of(trips.attrs.get("scenario"))
    if note:
        print(note)
    return 0


def _zone_note_of(text) -> str | None:
    """The local-time line of a results file's scenario (None if the file has none)."""
    import tomllib

    from .local_time import zone_note
    from .scenario import Scenario

    try:
        return zone_note(Scenario.from_dict(tomllib.loads(str(text))))
    except (OwmError, tomllib.TOMLDecodeError):
        return None


def _check_number(option, value, lo, hi, expected):
    """Refuse a command-line number outside (lo, hi] (NaN too) before any work."""
    if not (lo < value <= hi):  # False for NaN
        raise OwmError(f"{option} {value!r}; expected {expected}")


def _farm_maxima(sc, *, quiet, check=None):
    """Per-trip maxima of every turbine of a farm scenario, one site run at a time (each
    site's trips are dropped once reduced: memory of one site, not of the farm); ``check``
    (a site's scenario) refuses before any work, e.g. on the memory estimate of one site."""
    from . import compare, runs
    from .scenario import run

    if sc.vessels:
        raise OwmError(f"compare: scenario '{sc.title}' has a fleet (data.vessels); expected "
                       "one vessel (data.vessel)")
    sites = runs.site_scenarios(sc)
    if check is not None and sites:
        check(sites[0][1])
    prog = _Progress("sites", enabled=not quiet)
    per_site = {}
    try:
        for k, (name, site_sc) in enumerate(sites):
            site_sc.validate(source=f"{sc.title}, site {name}")
            per_site[name] = compare.trip_maxima(run(site_sc, window_grid=False).trips)
            prog(k + 1, len(sites))
    finally:
        prog.close()
    return compare.farm_maxima(per_site)


def _cmd_compare(args):
    from . import compare
    from .scenario import Scenario, run, stage_only, write_groups

    _check_number("--msi", args.msi, 0.0, 100.0, "an MSI limit in (0, 100] [%]")
    _check_number("--bow", args.bow, 0.0, 10.0, "a bow-heave limit in (0, 10] [m]")
    sc = Scenario.from_toml(args.scenario)
    if args.bow_statistic:
        sc.bow_statistic = args.bow_statistic
    out = _checked_out(args, sc, suffix="_compare")
    if sc.farm_layout:
        maxima = _farm_maxima(sc, quiet=args.quiet,
                              check=lambda s: _check_memory(args, s, long_runs=False))
    else:
        _check_memory(args, sc, long_runs=False)
        prog = _Progress("sea states", enabled=not args.quiet)  # the engine counts states
        try:
            res = run(sc, progress=stage_only("trips", prog), window_grid=False)
        finally:
            prog.close()
        if "member" in res.trips.dims:
            raise OwmError("compare: the scenario is an ensemble; compare needs deterministic "
                           "data")
        maxima = compare.trip_maxima(res.trips)
    cal = compare.calibrate(maxima)
    pick = compare.calibrate(maxima, msi_limits=[args.msi], bow_limits=[args.bow]).isel(
        msi_limit=0, bow_heave_limit=0)
    hs_out, hs_site = float(pick["hs_sail_out_limit"]), float(pick["hs_site_limit"])
    monthly = compare.monthly_rates(maxima, msi_limit=float(pick["msi_limit"]),
                                    bow_heave_limit=float(pick["bow_heave_limit"]),
                                    hs_sail_out_limit=hs_out, hs_site_limit=hs_site)
    n, unk = cal.attrs["n_known"], cal.attrs["n_unknown"]
    sites = None
    if "site" in maxima.dims:
        sites = compare.site_calibration(maxima, msi_limit=float(pick["msi_limit"]),
                                         bow_heave_limit=float(pick["bow_heave_limit"]))
        print(f"{sc.title}: farm of {maxima.sizes['site']} sites × {maxima.sizes['trip']} "
              "departures; farm-wide figures pool every (site, departure) pair as one trip, "
              "feasible when that turbine is reachable")
    print(f"{sc.title}: {n} trips with known states, {unk} unknown (counted apart)")
    print("\nThreshold sweep: motion-planner success rate [%] / calibrated Hs pair "
          "[m] / disagreement FP+FN [%]")
    table = cal.to_dataframe()[["success_rate_motion", "hs_sail_out_limit", "hs_site_limit",
                                "false_positive", "false_negative"]]
    table = table.assign(
        success=(100 * table.success_rate_motion).round(1),
        hs_pair=table.hs_sail_out_limit.map("{:.2f}".format) + "/" + table.hs_site_limit.map(
            "{:.2f}".format),
        disagree=(100 * (table.false_positive + table.false_negative)).round(1),
    )[["success", "hs_pair", "disagree"]]
    print(table.unstack("bow_heave_limit").to_string())
    print(f"\nMonthly success rates [%] for MSI {float(pick['msi_limit']):g} %, bow heave "
          f"{float(pick['bow_heave_limit']):.2f} m  ↔  Hs {hs_out:.2f} m out, {hs_site:.2f} m site")
    mt = monthly.to_dataframe()[["success_rate_motion", "success_rate_hs", "n_known",
                                 "n_unknown"]]
    mt[["success_rate_motion", "success_rate_hs"]] *= 100
    print(mt.round(1).to_string())
    if sites is not None:
        st = sites.to_dataframe()
        table = st.assign(
            success_motion=(100 * st.success_rate_motion).round(1),
            success_hs=(100 * st.success_rate_hs).round(1),
            hs_pair=st.hs_sail_out_limit.map("{:.2f}".format) + "/"
            + st.hs_site_limit.map("{:.2f}".format),
            disagree=(100 * (st.false_positive + st.false_negative)).round(1),
        )[["success_motion", "success_hs", "hs_pair", "disagree"]]
        print(f"\nPer site (each turbine's trips alone), MSI {float(pick['msi_limit']):g} %, "
              f"bow heave {float(pick['bow_heave_limit']):.2f} m: success [%], its own "
              "calibrated Hs pair [m], disagreement [%]")
        print(table.to_string())
    if out is not None:
        sweep = compare.threshold_sweep(maxima)
        groups = {"/": maxima, "sweep": sweep, "calibration": cal, "monthly": monthly}
        if sites is not None:
            groups["sites"] = sites
        path = write_groups(out, groups)
        print(f"comparison written to {path}")
    return 0


def _cmd_sensitivity(args):
    from .scenario import Scenario, forecast_sensitivity

    _check_number("--fraction", args.fraction, 0.0, 0.9,
                  "a relative perturbation in (0, 0.9], e.g. 0.1 for ±10 %")
    sc = Scenario.from_toml(args.scenario)
    out = forecast_sensitivity(sc, fraction=args.fraction)
    print(f"{sc.title}: ±{args.fraction:.0%} perturbations, {out.sizes['trip']} trips")
    df = out[["changed_trips", "changed_cells"]].to_dataframe()
    df["feasible_trips"] = out["feasible"].sum("trip").values
    df["unknown_trips"] = out["unknown"].sum("trip").values  # never feasible, counted apart
    print(df.to_string())
    return 0


def _cmd_routes(args):
    from . import compare
    from .scenario import Scenario, run_routes

    sc = Scenario.from_toml(args.scenario)
    rc = compare.route_choice(run_routes(sc), criterion=args.criterion)
    print(f"{sc.title}: route chosen per departure (lowest sail-out {args.criterion})")
    print(f"  chosen: {rc.attrs['counts']}")
    print(f"  success rate with the choice {rc.attrs['success_rate_choice']:.1%}, on the fixed "
          f"route {rc.attrs['success_rate_fixed']:.1%}")
    return 0


def _cmd_validate(args):
    from . import validation
    from .scenario import Scenario, load_inputs, make_engine

    sc = Scenario.from_toml(args.scenario)
    met, bathy, rao = load_inputs(sc)
    log = validation.read_motion_log(args.log, format=args.format,
                                     sensor_point=tuple(args.sensor_point))  # fmt: skip
    bow = tuple(float(v) for v in rao.attrs["bow_point"][:2])
    stats = validation.window_statistics(log, window=args.window, bow_point=bow,
                                         measure=sc.msi_measure)  # fmt: skip
    pred = validation.predict_windows(stats, met, bathy, make_engine(sc, rao),
                                      measure=sc.msi_measure, msi_channel=sc.msi_point)
    cmp = validation.compare_windows(stats, pred, msi_limit=sc.msi_sail_out_limit,
                                     bow_heave_limit=sc.criteria().bow_heave_limit)
    print(f"{args.log}: {stats.sizes['window']} windows of {args.window}")
    for q in ("bow_heave", "msi", "heave"):
        c = cmp[q]
        print(f"  {q:9s} bias {c['bias']:+.3f}  rmse {c['rmse']:.3f}  scatter index "
              f"{c['scatter_index']:.1%}  r {c['correlation']:.2f}  (n = {c['n']})")
    d = cmp["decisions"]
    print("  go/no-go: " + ", ".join(f"{k.replace('_', ' ')} {v:.0%}" for k, v in d.items()))
    return 0


def _check_sample_folder(folder: Path, targets, *, overwrite: bool, default: bool) -> None:
    """The rules of ``sample-data --out``: a folder (or a new one); the files it would replace
    are owm_panel's own sample files, replaced in another folder than the default only with
    ``--overwrite``."""
    from .runs.output import owm_panel_attrs

    if folder.exists() and not folder.is_dir():
        raise OwmError(f"sample-data --out '{folder}': is not a folder; expected a folder for "
                       "the sample files")
    for path in targets:
        if not (path.exists() or path.is_symlink()):
            continue
        ours = path.is_file() and (path.suffix != ".nc" or (
            (owm_panel_attrs(path) or {}).get("schema", "").startswith(
                ("metocean/", "bathymetry/"))))
        if not ours:
            raise OwmError(f"sample-data --out '{folder}': '{path.name}' exists and is not an "
                           "owm_panel sample file; expected a folder without it (owm-panel "
                           "replaces only its own files)")
        if not (overwrite or default):
            raise OwmError(f"sample-data --out '{folder}': '{path.name}' exists; expected "
                           "--overwrite to replace the sample files there, or another folder")


def _cmd_sample_data(args):
    from . import synthetic

    if args.long_hindcast:
        import numpy as np

        start, end = args.long_hindcast
        out = Path(args.out) if args.out != str(SAMPLE_DIR) else SAMPLE_DIR / "long_hindcast"
        _check_sample_folder(out, sorted(out.glob("hindcast_*.nc")) if out.is_dir() else [],
                             overwrite=args.overwrite, default=args.out == str(SAMPLE_DIR))
        prog = _Progress("files")
        try:
            paths = synthetic.write_long_hindcast(out, start=start, end=end,
                                                  rng=np.random.default_rng(args.seed),
                                                  progress=prog)
        finally:
            prog.close()
        print(f"{len(paths)} files in {out} ({paths[0].name} … {paths[-1].name})")
        return 0
    out = Path(args.out)
    _check_sample_folder(out, [out / name for name in synthetic.PRODUCTS.values()],
                         overwrite=args.overwrite, default=out.resolve() == SAMPLE_DIR)
    paths = synthetic.build_sample_data(out)
    for p in paths if isinstance(paths, list | tuple) else paths.values():
        print(p)
    return 0


def _cmd_serve(args):
    # the app is imported here only: the command line and the app import each other nowhere
    # else. The opening plan's warm-up run (no Panel needed) runs while Panel & co. are imported
    from .app.state import start_warm_up

    start_warm_up(args.scenario, data_dir=args.data_dir)
    from .app.main import serve

    return serve(args.scenario, port=args.port, address=args.address, show=not args.no_show,
                 data_dir=args.data_dir, check_unused_sessions_ms=args.check_unused_sessions,
                 unused_session_lifetime_ms=args.unused_session_lifetime,
                 allow_hosts=args.allow_host)


def build_parser():
    from .response import BOW_STATISTICS

    p = argparse.ArgumentParser(prog="owm-panel", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="simulate a scenario and print the feasible departures")
    r.add_argument("scenario", help="scenario TOML file")
    r.add_argument("--out", help="write the results (NetCDF) here; a path ending in / is a "
                                 "folder (the file is named after the scenario)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace an existing results file at --out (never any other file)")
    r.add_argument("--engine", choices=["direct", "cached"], help="override the scenario's")
    r.add_argument("--bow-statistic", choices=list(BOW_STATISTICS), default=None,
                   help="bow heave judged against the ladder limit (default: the scenario's "
                        "criteria.bow_statistic, significant_amplitude = 2√m0 as in the seed)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--chunk-days", type=int, default=None, metavar="N",
                   help="simulate N days of departures at a time, written as they complete "
                        "(long hindcasts; needs --out)")
    r.add_argument("--resume", action="store_true",
                   help="reuse the completed chunks of an interrupted run with the same --out")
    r.add_argument("--dask", metavar="CLUSTER", default=None,
                   help="run the chunks on dask.distributed: local, local:N (N worker "
                        "processes) or a scheduler address tcp://host:8786")
    r.add_argument("--memory-limit", type=float, default=None, metavar="GB",
                   help="refuse a run whose estimated peak memory is above GB (default: 80 %% "
                        "of the memory available)")
    r.add_argument("--trips-only", action="store_true",
                   help="keep the per-trip results only, not every time step (decades of data)")
    r.set_defaults(func=_cmd_run)

    n = sub.add_parser("new", help="write a ready-to-run scenario from a metocean file, a port "
                                   "and a site")
    n.add_argument("scenario", help="scenario TOML file to write (never replaced unless "
                                    "--overwrite)")
    n.add_argument("--metocean", required=True, nargs="+", metavar="FILE",
                   help="metocean file(s): NORA3 CSV/NetCDF, ERA5, CMEMS model or in-situ, "
                        "owm_panel")
    n.add_argument("--port", required=True, type=_lonlat, metavar="LON,LAT", help="port [°]")
    n.add_argument("--site", required=True, type=_lonlat, metavar="LON,LAT",
                   help="turbine (site) [°]")
    n.add_argument("--vessel", default=None, metavar="FILE",
                   help="RAO file (default: the shipped demo CTV)")
    where = n.add_mutually_exclusive_group(required=True)
    where.add_argument("--bathymetry", default=None, metavar="FILE", help="bathymetry grid")
    where.add_argument("--depth", type=float, default=None, metavar="D",
                       help="constant still-water depth [m] instead of a bathymetry")
    n.add_argument("--farm", default=None, metavar="LAYOUT",
                   help="farm layout CSV (longitude, latitude): every turbine a site, reached "
                        "from --site (the end of the route)")
    n.add_argument("--speed", type=float, default=21.0, help="transit speed [kn]")
    n.add_argument("--name", default=None, help="the scenario's name")
    n.add_argument("--overwrite", action="store_true", help="replace an existing scenario file")
    n.set_defaults(func=_cmd_new)

    w = sub.add_parser("windows", help="print the Figure-10 window grid of a results file")
    w.add_argument("results", help="NetCDF written by 'owm-panel run --out'")
    w.add_argument("--site", default=None, help="a farm's site: its own grid (default: the "
                                                "farm-wide grid)")
    w.add_argument("--vessel", default=None, help="a fleet's vessel")
    w.set_defaults(func=_cmd_windows)

    c = sub.add_parser("compare", help="motion-based vs Hs-threshold planning over a hindcast")
    c.add_argument("scenario", help="scenario TOML file (a hindcast)")
    c.add_argument("--msi", type=float, default=25.0, help="MSI limit for the monthly table [%%]")
    c.add_argument("--bow", type=float, default=0.6, help="bow-heave limit for it [m]")
    c.add_argument("--bow-statistic", choices=list(BOW_STATISTICS), default=None,
                   help="bow heave judged against the limits (default: the scenario's)")
    c.add_argument("--out", help="write maxima, sweep, calibration and monthly rates (NetCDF)")
    c.add_argument("--overwrite", action="store_true",
                   help="replace an existing comparison file at --out (never any other file)")
    c.add_argument("--memory-limit", type=float, default=None, metavar="GB",
                   help="refuse a comparison whose estimated peak memory (one site's run) is "
                        "above GB (default: 80 %% of the memory available)")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(func=_cmd_compare)

    e = sub.add_parser("sensitivity", help="the ±10 %% forecast-sensitivity study")
    e.add_argument("scenario", help="scenario TOML file (a forecast)")
    e.add_argument("--fraction", type=float, default=0.1, help="relative perturbation")
    e.set_defaults(func=_cmd_sensitivity)

    o = sub.add_parser("routes", help="choose, per departure, among the scenario's routes")
    o.add_argument("scenario", help="scenario TOML with route.alternatives")
    o.add_argument("--criterion", choices=["msi", "msdv"], default="msi")
    o.set_defaults(func=_cmd_routes)

    va = sub.add_parser("validate", help="compare a measured motion log with the predictions")
    va.add_argument("log", help="motion log (CSV as documented in owm_panel.validation, or "
                                "NMEA $PASHR + $GPGGA + $GPZDA)")
    va.add_argument("scenario", help="scenario TOML giving the metocean data and the vessel")
    va.add_argument("--format", choices=["auto", "csv", "nmea"], default="auto")
    va.add_argument("--window", default="20min", help="statistics window (pandas offset)")
    va.add_argument("--sensor-point", type=float, nargs=2, default=(0.0, 0.0),
                    metavar=("X", "Y"), help="sensor position from the RAO reference point [m]")
    va.set_defaults(func=_cmd_validate)

    s = sub.add_parser("sample-data", help="rebuild the shipped sample data")
    s.add_argument("--out", default=str(SAMPLE_DIR), help="folder (default: sample_data/)")
    s.add_argument("--long-hindcast", nargs=2, metavar=("START", "END"), default=None,
                   help="instead: the long synthetic hindcast of the benchmarks, e.g. "
                        "1990-10-01T00 2020-04-01T00, 4 files a year, into "
                        "sample_data/long_hindcast/ (not committed)")
    s.add_argument("--overwrite", action="store_true",
                   help="replace the sample files already in --out (owm_panel's own only)")
    s.add_argument("--seed", type=int, default=8, help="seed of the long hindcast's weather")
    s.set_defaults(func=_cmd_sample_data)

    v = sub.add_parser("serve", help="open the interactive planning app in a browser")
    v.add_argument("scenario", nargs="?", default=None,
                   help="scenario TOML file (default: the Horns Rev 3 forecast sample)")
    v.add_argument("--port", type=int, default=5006, help="TCP port; 0 picks a free one")
    v.add_argument("--address", default="127.0.0.1", help="interface (default: loopback)")
    v.add_argument("--data-dir", default=None,
                   help="folder the app may read besides the shipped samples")
    v.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="also answer requests for this host name (repeatable; default: only "
                        "loopback names and --address)")
    v.add_argument("--no-show", action="store_true", help="do not open a browser tab")
    v.add_argument("--check-unused-sessions", type=int, default=None, metavar="MS",
                   help="look for sessions whose browser has gone every MS milliseconds "
                        "(default 17000)")
    v.add_argument("--unused-session-lifetime", type=int, default=None, metavar="MS",
                   help="discard such a session after MS milliseconds (default 15000)")
    v.set_defaults(func=_cmd_serve)

    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except OwmError as exc:
        print(f"owm-panel: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("owm-panel: interrupted; no partial result was written", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
