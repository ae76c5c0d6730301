"""One planning session (:class:`PlanState`) and the server's warm-up run
(:func:`start_warm_up`).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import logging
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import param
import xarray as xr

from ... import compare, metocean, sizing, windows
from ...errors import OwmError, ScenarioError
from ...files import file_key
from ...route import Route
from ...scenario import (
    Results,
    Scenario,
)
from . import shared
from .data import (
    COASTLINE,
    DEFAULT_SCENARIO,
    MAP_LAYERS,
    MAX_UPLOAD_BYTES,
    SAMPLE_DIR,
    DataFolder,
    read_coastline,
)
from .new_plan import assumed_words
from .shared import prefetch_work_durations, state_memo, wait_for_warm_up
from .tables import departures_table, live_grid
from .words import day_lines, failing_criteria, site_zone, too_long_at_sea

#: The constant depth taken when the bathymetry chooser is set to none (as the new plan). [m]
DEFAULT_DEPTH_M = 20.0
#: Scenario parameters judged from stored maxima (no physics).
CRITERIA_PARAMETERS = ("msi_sail_out_limit", "msi_sail_in_limit", "rung_spacing", "rungs",
                       "require_sail_in")
#: Scenario parameters that change the trips but not the window grid.
TRIP_PARAMETERS = ("operation_hours", "departure_hours", "max_time_at_sea_hours")
#: Scenario parameters that are not plan inputs (a change of them re-runs nothing).
NOT_INPUTS = ("name", "title", "base_dir")


def _plan_shape(out: Results) -> tuple:
    """What decides whether the views' plots can take a run's results as new columns: the
    window grid's and the ensemble's sizes (a trip of any length is sent as new columns)."""
    grid = None if out.grid is None else tuple(out.grid.sizes.items())
    return grid, out.trips.sizes.get("member", 0)


def _run_notes(out: Results, *, grid_kept: bool) -> str:
    notes = ["window grid kept"] if grid_kept else []
    if out.states_evaluated is not None and out.states_found:
        total = out.states_evaluated + out.states_found
        notes.append(f"{out.states_evaluated:,} of {total:,} states new")
    return f" ({'; '.join(notes)})" if notes else ""


def start_warm_up(scenario_path=None, *, data_dir=None) -> concurrent.futures.Future:
    """Simulate a server's opening plan once, in a thread of its own, so that its sessions
    open with the results (:meth:`PlanState.run_cached`).

    ``owm-panel serve`` starts it before it imports Panel, HoloViews and Bokeh: the forecast
    then runs while they are imported instead of beside the building of the first page. A
    second call with the same arguments returns the first call's future.

    Returns
    -------
    concurrent.futures.Future
        Done when the run has ended (its result is None; an error is the run's to report).

    Raises
    ------
    ScenarioError
        If the scenario or the data folder cannot be opened (said in the terminal, before
        the server starts).
    """
    key = (None if scenario_path is None else str(scenario_path),
           None if data_dir is None else str(data_dir))

    def start():
        first = PlanState(data_dir=data_dir, scenario_path=scenario_path)
        if first.error:
            raise ScenarioError(first.error)
        return lambda: asyncio.run(first.run())

    return shared.warm_up_once(key, start)


# --------------------------------------------------------------------------------------------
# The session
# --------------------------------------------------------------------------------------------
class PlanState(param.Parameterized):
    """One planning session: the scenario, the files it may read, results and selection.

    Parameters
    ----------
    data_dir : path, optional
        The configured data folder (default: the shipped ``sample_data/``).
    scenario_path : path, optional
        Scenario to open (default: the Horns Rev 3 forecast sample); a file that cannot be
        opened leaves the default inputs and says why in ``error``.
    """

    scenario = param.ClassSelector(class_=Scenario, constant=True,
                                   doc="The plan's inputs (one object per session)")
    scenario_file = param.Selector(default=None, objects=[], allow_None=True,
                                   label="Scenario", check_on_set=False,
                                   doc="Shipped samples and TOML files under the data folder")
    metocean_files = param.ListSelector(default=[], objects=[], label="Metocean data",
                                        doc="Forecast or hindcast file(s), merged on read")
    bathymetry_file = param.Selector(default=None, objects=[], allow_None=True,
                                     check_on_set=False, label="Bathymetry")
    vessel_file = param.Selector(default=None, objects=[], allow_None=True,
                                 check_on_set=False, label="Vessel (RAO file)",
                                 doc="The shipped demo CTV or an RAO file under the data folder")
    landing = param.Number(default=180.0, bounds=(0.0, 359.0), step=1.0,
                           label="Boat-landing orientation [°]",
                           doc="Direction the ladder faces, clockwise from N; the bow points "
                               "the opposite way")
    auto_run = param.Boolean(default=True, label="Re-run when the plan changes",
                             doc="Re-simulate automatically after a route, speed, schedule or "
                                 "engine change")

    evaluated = param.Parameter(default=None, doc="Trips judged against the current criteria")
    grid = param.Parameter(default=None, doc="Window grid judged against the current criteria")
    comparison = param.Dict(default={}, doc="Hs-threshold comparison products")
    selected_trip = param.Integer(default=0, bounds=(0, None), doc="Position of the selected trip")
    trip = param.Parameter(default=None, doc=(
        "The selected trip's steps (time, phase, position, motions, metocean); changes with "
        "the selection or a run, never with the criteria"))
    verdict = param.Dict(default={}, doc=(
        "The selected trip judged against the current criteria: departure, feasible, unknown, "
        "failure, failure_time, failure_lon, failure_lat, limits (MSI out [%], bow heave [m], "
        "MSI in [%]), why"))
    failure_point = param.Parameter(default=None, doc=(
        "(lon, lat) of the selected trip's first failure, None if none; set only when it moves"))
    cursor_time = param.Parameter(default=None, doc="Time under the cursor in the trip plot")
    generation = param.Integer(default=0, doc="Count of changes to the run inputs")
    stale = param.Boolean(default=True, doc="The results do not reflect the current inputs")
    running = param.Boolean(default=False)
    progress = param.Integer(default=0, bounds=(0, 100), doc="Progress of the current run [%]")
    status = param.String(default="", doc="Last message (one line)")
    error = param.String(default="", doc="Last user error (one line), empty when none")
    refusal = param.Dict(default={}, doc=(
        "The change the plan refused, in the planner's words: {'where': 'schedule', 'route' "
        "or 'plan', 'text': ...}; empty when the last change was accepted"))

    def __init__(self, *, data_dir=None, scenario_path=None):
        super().__init__(scenario=Scenario())
        #: Context manager factory wrapped around each batch of result updates,
        #: ``batch(structural=...)`` (``structural``: the plots are rebuilt, e.g. the first
        #: results or a grid of another shape): the app installs Panel's ``hold``.
        self.batch = lambda *, structural=False: contextlib.nullcontext()
        self.folder = DataFolder(SAMPLE_DIR if data_dir is None else data_dir)
        self._trip_key = None
        self._grid_key = None  # (window grid, criteria) of the grid shown
        self._run: Results | None = None
        self._grid_dirty = True
        self._rerun = False
        self._changed = set()  # the scenario parameters of the last input change
        self._syncing = False  # the choosers being set from the scenario
        self._refresh_catalogue()
        self.scenario.param.watch(self._on_criteria, list(CRITERIA_PARAMETERS))
        inputs = [p for p in self.scenario.param if p not in (*CRITERIA_PARAMETERS,
                                                              *NOT_INPUTS)]
        self.scenario.param.watch(self._on_inputs, inputs)
        self.scenario.param.watch(self._sync_files, ["metocean", "bathymetry", "vessel",
                                                     "landings"])
        self.scenario.param.watch(self._on_depth, ["depth"])
        self.param.watch(self._on_scenario_file, ["scenario_file"])
        self.param.watch(self._on_file_choice, ["metocean_files", "bathymetry_file",
                                                "vessel_file", "landing"])
        self.param.watch(self._on_selection, ["selected_trip"])
        self.load_scenario(DEFAULT_SCENARIO if scenario_path is None else scenario_path)

    # --- loading -------------------------------------------------------------------------
    def _refresh_catalogue(self):
        cat = self.folder.catalogue()
        self._catalogue = cat
        self.param.scenario_file.objects = dict(cat["scenario"])
        self.param.metocean_files.objects = dict(cat["metocean"])
        self.param.bathymetry_file.objects = dict(cat["bathymetry"])
        self.param.vessel_file.objects = dict(cat["vessel"])

    def _offer(self, parameter, path: str):
        """Make ``path`` a choice of ``parameter`` (a missing file is offered, marked)."""
        # by label (param keeps a dict's labels in ``names``): no server path shown
        objects = dict(parameter.names) if parameter.names else {
            self.folder.label(o): o for o in parameter.objects}
        if path not in objects.values():
            tag = "" if Path(path).exists() else " (not found)"
            objects[self.folder.label(path) + tag] = path
            parameter.objects = objects

    def load_scenario(self, path) -> bool:
        """Open a scenario file from a readable folder; on error keep the current plan.

        Returns whether it was loaded; the reason of a refusal is in ``error``.
        """
        try:
            real = self.folder.resolve(path, what="scenario file")
            if real.suffix.lower() != ".toml":
                raise ScenarioError(f"scenario file '{path}': suffix '{real.suffix}'; expected "
                                    "a .toml file")
            new = Scenario.from_toml(real)
            self.folder.check_scenario(new, source=str(path))
        except OwmError as exc:
            return self.fail(exc)
        self._install(new, label=str(real))
        return True

    def load_upload(self, filename: str, data: bytes) -> bool:
        """Open an uploaded scenario (TOML text only; relative paths under the data folder).

        Returns whether it was loaded; the reason of a refusal is in ``error``.
        """
        name = Path(str(filename or "upload")).name
        try:
            if not name.lower().endswith(".toml"):
                raise ScenarioError(f"upload '{name}': not a .toml file; expected a scenario "
                                    "TOML file")
            if data is None or len(data) > MAX_UPLOAD_BYTES:
                size = 0 if data is None else len(data)
                raise ScenarioError(f"upload '{name}': {size} bytes; expected at most "
                                    f"{MAX_UPLOAD_BYTES} bytes (a scenario file)")
            try:
                text = bytes(data).decode("utf-8")
                raw = tomllib.loads(text)
            except UnicodeDecodeError as exc:
                raise ScenarioError(f"upload '{name}': not UTF-8 text ({exc.reason} at byte "
                                    f"{exc.start}); expected a TOML file") from None
            except tomllib.TOMLDecodeError as exc:
                raise ScenarioError(f"upload '{name}': not valid TOML ({exc}); expected a "
                                    "scenario file") from None
            new = Scenario.from_dict(raw, base_dir=self.folder.root, source=name)
            self.folder.check_scenario(new, source=name)
        except OwmError as exc:
            return self.fail(exc)
        self._install(new, label=f"upload: {name}")
        return True

    def open_scenario(self, new: Scenario, *, label: str) -> bool:
        """Open a scenario made in the session (the data card's new plan), under ``label``
        ("new: …") in the scenario chooser. Returns whether it was opened (see ``error``)."""
        try:
            self.folder.check_scenario(new, source=new.title)
        except OwmError as exc:
            return self.fail(exc)
        self._install(new, label=label)
        return True

    def _install(self, new: Scenario, *, label: str):
        values = {k: v for k, v in new.param.values().items() if k != "name"}
        self._loading = True
        try:
            with param.parameterized.batch_call_watchers(self.scenario):
                self.scenario.param.update(**values)
            objects = dict(self.param.scenario_file.objects)
            if label not in objects.values():
                made = label.startswith(("upload", "new: "))  # no file: the label itself
                objects[label if made else self.folder.label(label)] = label
                self.param.scenario_file.objects = objects
            with param.parameterized.discard_events(self):
                self.scenario_file = label
        finally:
            self._loading = False
        self._sync_files()
        self._grid_dirty = True
        self._run = None
        self._trip_key = self._grid_key = None
        self.param.update(evaluated=None, grid=None, trip=None, verdict={}, failure_point=None,
                          comparison={},
                          selected_trip=0, cursor_time=None, error="", stale=True, refusal={},
                          status=f"opened {self.scenario.title}",
                          generation=self.generation + 1)

    def _on_scenario_file(self, *events):
        new = events[-1].new
        if self._loading or new is None or str(new).startswith(("upload: ", "new: ")):
            return
        self.load_scenario(new)

    def _sync_files(self, *events):
        """Show the scenario's files (and first landing) in the choosers."""
        sc = self.scenario
        met = [str(self._real(p)) for p in sc.metocean]
        for p in met:
            self._offer(self.param.metocean_files, p)
        paths = {"bathymetry_file": sc.bathymetry, "vessel_file": sc.vessel}
        values = {"metocean_files": met}
        for name, p in paths.items():
            if p:
                values[name] = str(self._real(p))
                self._offer(self.param[name], values[name])
        if not sc.bathymetry:  # a constant depth (data.depth): no bathymetry file chosen
            values["bathymetry_file"] = None
        if sc.landings:
            values["landing"] = float(sc.landings[0]) % 360.0
        # with events, so that the choosers show the files; not taken back as a user's choice
        self._syncing = True
        try:
            self.param.update(**values)
        finally:
            self._syncing = False

    def _real(self, p) -> Path:
        return self.scenario.path(p).resolve()

    def _on_file_choice(self, *events):
        if self._syncing:
            return
        for event in events:
            self._file_choice(event)

    def _file_choice(self, event):
        sc = self.scenario
        try:
            if event.name == "landing":
                if not sc.landings or float(sc.landings[0]) != float(event.new):
                    sc.landings = [float(event.new), *sc.landings[1:]]
                return
            if event.name == "metocean_files":
                paths = [str(self.folder.resolve(p, what="metocean file")) for p in event.new]
                if paths and paths != [str(self._real(p)) for p in sc.metocean]:
                    sc.metocean = paths
                return
            if event.new is None:
                if event.name == "bathymetry_file" and sc.bathymetry:  # the constant depth
                    with param.parameterized.batch_call_watchers(sc):
                        sc.param.update(bathymetry="", depth=sc.depth or DEFAULT_DEPTH_M)
                return
            path = str(self.folder.resolve(event.new, what=event.name.replace("_", " ")))
            field = event.name.replace("_file", "")
            if path != str(self._real(getattr(sc, field))):
                # a bathymetry file replaces a constant depth
                extra = {"depth": None} if field == "bathymetry" else {}
                with param.parameterized.batch_call_watchers(sc):
                    sc.param.update(**{field: path, **extra})
        except OwmError as exc:
            self.fail(exc)

    def _on_depth(self, *events):
        """A constant depth typed in replaces the bathymetry file."""
        sc = self.scenario
        if sc.depth is not None and sc.bathymetry and not getattr(self, "_loading", False):
            sc.bathymetry = ""

    # --- reactions to scenario changes ----------------------------------------------------
    def _on_inputs(self, *events):
        names = {e.name for e in events}
        self._changed = names
        if names - set(TRIP_PARAMETERS):
            self._grid_dirty = True
        self.param.update(stale=True, generation=self.generation + 1, refusal={})

    def _refuse(self, exc) -> bool:
        """A plan the run cannot take: said in the planner's words where they apply (the
        schedule's time at sea), next to the widget (``refusal``) and in ``error``."""
        changed = self._changed
        cause = ("time at sea" if "max_time_at_sea_hours" in changed else "route"
                 if changed & {"route_out", "route_back", "back_speed_kn"} else "work")
        text = too_long_at_sea(self.scenario, cause=cause)
        where = "schedule" if text and cause != "route" else "route" if text else "plan"
        self.refusal = {"where": where, "text": text or str(exc).replace("\n", " ")}
        return self.fail(self.refusal["text"])

    def _on_criteria(self, *events):
        if self._run is not None:
            self._evaluate(structural=False)

    def _on_selection(self, *events):
        self._select(keep_cursor=False)

    # --- run ---------------------------------------------------------------------------------
    def snapshot(self) -> Scenario:
        """A validated copy of the scenario that a worker thread may read alone."""
        return Scenario.from_dict(self.scenario.to_dict(), base_dir=self.scenario.base_dir,
                                  source=self.scenario.title)

    def _progress(self, fraction: float):
        value = round(100 * fraction)
        if value != self.progress:
            self.progress = value  # from the worker thread: Panel forwards on the next tick

    async def run(self) -> bool:
        """Simulate the current plan in a worker thread; returns whether results are current.

        A call during a run asks for one more run after it (the latest inputs win).
        """
        if self.running:
            self._rerun = True
            return False
        held = self._run_held()
        if held is not None:
            await self._look_ahead(*held)
            return True
        self.param.update(running=True, progress=0, error="")
        try:
            while True:
                self._rerun = False
                generation = self.generation
                try:
                    self.folder.check_scenario(self.scenario, source=self.scenario.title)
                    snap = self.snapshot()
                    # refused before it starts if it would not fit (docs/input_checks.md)
                    estimate = sizing.check_memory(snap, label=self.scenario.title)
                except OwmError as exc:
                    return self._refuse(exc)
                reuse = None if self._grid_dirty or self._run is None else self._run.grid
                self._grid_dirty = False  # a grid input changed during the run sets it again
                out, memo, flight = shared.RUNS.get(snap, self.folder), None, None
                if out is None:
                    flight, mine = shared.RUNS.claim(snap, self.folder)
                    if not mine:  # another session runs this very plan: wait for it
                        self.status = "running… (the same plan, for another session)"
                        out, flight = await asyncio.wrap_future(flight), None
                if out is None:  # nobody else runs it (or that run failed): run it here
                    self.status = f"running… (estimated peak memory {estimate.peak_text})"
                    memo = state_memo(snap)
                    try:
                        out = await asyncio.to_thread(shared.run_plan, snap, grid=reuse,
                                                      progress=self._progress, memo=memo)
                    except OwmError as exc:
                        self._grid_dirty = self._grid_dirty or reuse is None
                        return self.fail(exc)
                    finally:  # also on a failure: then the waiters run it themselves
                        shared.RUNS.land(flight, snap, self.folder, out)
                fresh = self._settle(snap, out, generation=generation,
                                     grid_kept=reuse is not None)
                if fresh and memo is not None:
                    await self._look_ahead(snap, memo)
                if fresh or not (self._rerun or self.auto_run):
                    return fresh
        finally:
            self.param.update(running=False, progress=100 if not self.error else self.progress)

    def _settle(self, snap, out, *, generation, grid_kept) -> bool:
        """Show a run's results; returns whether they are those of the current inputs."""
        self._accept(out)
        fresh = generation == self.generation
        n = out.trips.sizes["trip"]
        # one update: the status line renders once
        self.param.update(stale=not fresh, refusal={},
                          status=f"{n} trips simulated in {out.seconds:.2f} s"
                          + _run_notes(out, grid_kept=grid_kept))
        return fresh

    async def _look_ahead(self, snap, memo):
        """After the results are shown: evaluate the work durations one step of the box either
        side (:func:`prefetch_work_durations`) in a worker thread, so that the next step finds
        every state. Part of the run (the Run button stays disabled while it runs), so that
        no thread outlives it; a failure is logged, never shown as the run's."""
        # first let the event loop send the results just shown: the look-ahead's thread would
        # compete with it for the GIL
        await asyncio.sleep(0.02)
        try:
            await asyncio.to_thread(prefetch_work_durations, snap, memo)
        except Exception:  # the results are shown already: a look-ahead only saves time later
            logging.getLogger(__name__).exception("look-ahead of work durations failed")

    def _run_held(self):
        """Show the current plan at once, in this thread, when every state it needs is held
        already (a step of the work-duration box after the look-ahead, departure hours, the
        longest time at sea): no physics, hence no worker thread and no progress to show.
        Returns ``(snapshot, memo)`` when it did; None (nothing changed) when a state needs
        evaluating: :meth:`run` then works in a worker thread, and reports any error."""
        if self._grid_dirty or self._run is None:
            return None  # the window grid's transits are re-run: a worker's job
        try:
            self.folder.check_scenario(self.scenario, source=self.scenario.title)
            snap = self.snapshot()
        except OwmError:
            return None
        memo = state_memo(snap)
        if memo is None or snap.speed_rule() is not None:
            return None
        generation = self.generation
        try:
            out = shared.run_plan(snap, grid=self._run.grid, memo=shared.HeldOnly(memo))
        except (shared.NotHeld, OwmError):
            return None
        shared.RUNS.put(snap, self.folder, out)
        self.error = ""
        self._settle(snap, out, generation=generation, grid_kept=True)
        return snap, memo

    def run_cached(self, *, wait_s: float = 0.0) -> bool:
        """Take the current plan's results from the shared cache of runs, if a session already
        computed them (no thread, no physics); returns whether it did.

        With ``wait_s`` > 0 it first waits, at most that long [s], for the server's warm-up
        run (:func:`start_warm_up`) to end: a server's first page is then built once, with
        the results, instead of empty and again when they arrive.
        """
        if wait_s > 0:
            wait_for_warm_up(wait_s)
        try:
            self.folder.check_scenario(self.scenario, source=self.scenario.title)
            out = shared.RUNS.get(self.snapshot(), self.folder)
        except OwmError:
            return False
        if out is None:
            return False
        self._grid_dirty = False
        self._accept(out)
        self.stale = False
        self.status = f"{out.trips.sizes['trip']} trips (results of an identical plan)"
        return True

    def _accept(self, out: Results):
        structural = self._run is None or _plan_shape(self._run) != _plan_shape(out)
        self._run = out
        n = out.trips.sizes["trip"]
        with param.parameterized.discard_events(self):
            self.selected_trip = min(self.selected_trip, n - 1)
        self._evaluate(structural=structural)

    def _evaluate(self, *, structural: bool):
        """Judge the stored maxima against the current criteria (no physics); ``structural``
        when the results themselves are new (a run), not only the limits."""
        out = self._run
        try:
            criteria = self.scenario.criteria()
        except OwmError as exc:
            self.fail(exc)
            return
        judged = [windows.apply_criteria(m, criteria) for m in out.maxima]
        control = out.trips if "member" not in out.trips.dims else out.trips.isel(member=0)
        # One Dataset construction: assigning variable by variable costs 20× more.
        data = {k: control.variables[k] for k in control.data_vars}
        data.update({k: judged[0].variables[k] for k in judged[0].data_vars if k != "departure"})
        if "over_time_at_sea" in data:  # back later than allowed (adapted speeds)
            ok, over = data["feasible"], data["over_time_at_sea"].values.astype(bool)
            data["feasible"] = ok.copy(data=ok.values & ~over)
        attrs = {k: v for k, v in control.attrs.items() if k != "bow_heave_limit_override"}
        evaluated = xr.Dataset(data, coords=control.coords, attrs={**attrs,
                                                                   **criteria.to_attrs()})
        grid = out.grid
        if grid is not None and "member" in grid.dims:
            grid = grid.isel(member=0)
        comparison = self._compare(criteria, judged)
        values = {"evaluated": evaluated, "comparison": comparison,
                  **self._selection(evaluated, comparison)}
        # The same grid under the same limits (a trip input changed): its views keep theirs.
        if self._grid_key is None or self._grid_key[0] is not out.grid or (
                self._grid_key[1] != criteria):
            values["grid"] = None if grid is None else live_grid(grid, criteria)
            self._grid_key = (out.grid, criteria)
        self._publish(values, structural=structural)

    def _publish(self, values: dict, *, structural=False):
        """Set result parameters in one batch (every view redraws once). A view that cannot
        draw them is a defect of the app, never the user's: it is logged with its traceback
        and said in ``error``, so that the page never waits on results that are not coming."""
        try:
            with self.batch(structural=structural):
                self.param.update(**values)  # one event: every view redraws once
        except Exception as exc:
            logging.getLogger(__name__).exception("the results could not be drawn")
            self.fail(f"the results could not be drawn ({type(exc).__name__}: {exc})")

    def _compare(self, criteria, judged) -> dict:
        out = self._run
        result = {"calibration": out.calibration, "current": None, "monthly": None,
                  "probability": None}
        tmax = out.trip_maxima
        known = ~(tmax["unknown_sail_out"] | tmax["unknown_operation"])
        if bool(known.any()):
            msi, bow = criteria.msi_sail_out_limit, criteria.bow_heave_limit
            current = compare.calibrate(tmax, msi_limits=[msi], bow_limits=[bow]).isel(
                msi_limit=0, bow_heave_limit=0)
            result["current"] = current
            result["monthly"] = compare.monthly_rates(
                tmax, msi_limit=msi, bow_heave_limit=bow,
                hs_sail_out_limit=float(current["hs_sail_out_limit"]),
                hs_site_limit=float(current["hs_site_limit"]))
        if len(judged) > 1:
            members = xr.concat(judged, dim="member", coords="minimal", compat="override")
            result["probability"] = compare.probability_of_success(members)
        return result

    def _select(self, *, keep_cursor=True):
        self._publish(self._selection(self.evaluated, self.comparison,
                                      keep_cursor=keep_cursor))

    def _selection(self, ev, comparison, *, keep_cursor=True) -> dict:
        """The selected trip (only when the selection or the run changed) and its verdict
        under the criteria of ``ev``, as parameter values."""
        out = self._run
        if ev is None or out is None:
            return {"trip": None, "verdict": {}, "failure_point": None}
        i = min(self.selected_trip, ev.sizes["trip"] - 1)
        values = {}
        if self._trip_key is None or self._trip_key[0] is not out or self._trip_key[1] != i:
            self._trip_key = (out, i)  # the run itself, not its id: ids are reused
            control = out.trips if "member" not in out.trips.dims else out.trips.isel(member=0)
            values["trip"] = control.isel(trip=i)
            if not keep_cursor:
                values["cursor_time"] = None
        one = ev.isel(trip=i)
        a = ev.attrs
        verdict = {
            "departure": one["departure"].values, "feasible": bool(one["feasible"]),
            "unknown": bool(one["unknown"]), "failure": str(one["failure"].values),
            "failure_time": one["failure_time"].values,
            "failure_lon": float(one["failure_lon"]), "failure_lat": float(one["failure_lat"]),
            "limits": (float(a["msi_sail_out_limit"]), float(a["bow_heave_limit"]),
                       float(a["msi_sail_in_limit"])),
            "require_sail_in": bool(a["require_sail_in"]),
            "why": self._why(ev, comparison, i),
            "failing": failing_criteria(ev, i),
            "time_zone": site_zone(self.scenario),  # local time beside UTC (display only)
        }
        values["verdict"] = verdict
        point = (verdict["failure_lon"], verdict["failure_lat"]) if verdict["failure"] else None
        if point != self.failure_point:  # the map redraws its markers only when it moves
            values["failure_point"] = point
        return values

    def fail(self, exc) -> bool:
        """Show ``exc`` as the session's error (one line) and clear the status; returns False
        (what a refused change returns)."""
        self.param.update(error=self.folder.redact(str(exc).replace("\n", " ")), status="")
        return False

    # --- route -------------------------------------------------------------------------------
    def route_table(self) -> pd.DataFrame:
        """Waypoints Port → Site: ``lon`` [°E], ``lat`` [°N], ``speed_kn`` of the leg starting
        there [kn] (the last point's speed is not used)."""
        pts = np.asarray(self.scenario.route_out, dtype=float).reshape(-1, 3)
        return pd.DataFrame({"lon": pts[:, 0], "lat": pts[:, 1], "speed_kn": pts[:, 2]})

    def set_route(self, points) -> bool:
        """Replace the waypoints ``[[lon °E, lat °N, speed kn], …]`` if they make a valid route
        (else keep the route and say why in ``error``). A separate way back keeps its own
        points but starts at the (possibly moved) site."""
        try:
            pts = [[float(x) for x in p] for p in points]
            for i, p in enumerate(pts):
                if len(p) != 3 or not all(np.isfinite(p)):
                    raise ScenarioError(f"route.out point {i} = {p}; expected [lon °E, lat °N, "
                                        "speed kn] with finite numbers")
            out = Route.from_points(pts, name="sail-out")
            back = [list(p) for p in self.scenario.route_back]
            if back:
                back[0][:2] = pts[-1][:2]
                way_back = Route.from_points(back, name="sail-in")
            else:
                way_back = out.reversed(speeds_kn=self.scenario.back_speed_kn, name="sail-in")
        except (OwmError, TypeError, ValueError) as exc:
            return self.fail(exc if isinstance(exc, OwmError) else ScenarioError(
                f"route.out: {exc}; expected rows of [lon °E, lat °N, speed kn]"))
        if pts == [list(map(float, p)) for p in self.scenario.route_out]:
            return True
        # refused before it is planned: the map and the table keep the route of the results
        text = too_long_at_sea(self.scenario, routes=(out, way_back), cause="route")
        if text:
            self.refusal = {"where": "route", "text": text}
            return self.fail(text)
        self.error = ""
        with param.parameterized.batch_call_watchers(self.scenario):
            self.scenario.route_out = pts
            if back:
                self.scenario.route_back = back
        return True

    def move_waypoints(self, lon, lat) -> bool:
        """Waypoints moved (or added, removed) on the map: positions change, each point keeps
        its leg speed; a new point takes the speed of the leg it splits."""
        old = np.asarray(self.scenario.route_out, dtype=float).reshape(-1, 3)
        lon, lat = np.asarray(lon, dtype=float), np.asarray(lat, dtype=float)
        speeds = old[np.minimum(np.arange(lon.size), len(old) - 1), 2]
        if lon.size > len(old):  # a point added at the end: the former last leg's speed
            speeds[len(old) - 1:] = old[max(len(old) - 2, 0), 2]
        return self.set_route(np.column_stack([lon, lat, speeds]).tolist())

    # --- selection ---------------------------------------------------------------------------
    def select_departure(self, departure) -> bool:
        """Select the trip leaving at ``departure``; returns whether one does."""
        ev = self.evaluated
        if ev is None:
            return False
        wanted = np.datetime64(pd.Timestamp(departure), "ns")
        hits = np.nonzero(ev["departure"].values == wanted)[0]
        if hits.size == 0:
            hours = ", ".join(f"{h:g}" for h in sorted(self.scenario.departure_hours))
            self.status = (f"no trip departs at {pd.Timestamp(wanted):%Y-%m-%d %H:%M} UTC "
                           f"(departure hours {hours})")
            return False
        self.selected_trip = int(hits[0])
        return True

    def select_cell(self, day: int, hour: int) -> bool:
        """Select the departure of a window-grid cell (row ``day``, column ``hour`` UTC)."""
        grid = self.grid
        if grid is None or not 0 <= day < grid.sizes["date"]:
            return False
        return self.select_departure(grid["date"].values[day] + np.timedelta64(int(hour), "h"))

    def vessel_at(self, when) -> tuple[float, float] | None:
        """Position (lon, lat) of the selected trip's vessel at ``when`` (None outside it)."""
        trip = self.trip
        if trip is None or when is None:
            return None
        at_sea = trip["phase"].values >= 0
        t = trip["time"].values[at_sea].astype("datetime64[ns]").view(np.int64)
        x = np.datetime64(pd.Timestamp(when), "ns").view(np.int64)
        if t.size == 0 or not t[0] <= x <= t[-1]:
            return None
        return (float(np.interp(x, t, trip["lon"].values[at_sea])),
                float(np.interp(x, t, trip["lat"].values[at_sea])))

    # --- words -------------------------------------------------------------------------------
    def why(self) -> str:
        """The "why" sentence of the selected trip (:func:`owm_panel.windows.explain`)."""
        if self.evaluated is None:
            return "Run the plan to see why a trip is feasible or not."
        return self._why(self.evaluated, self.comparison,
                         min(self.selected_trip, self.evaluated.sizes["trip"] - 1))

    @staticmethod
    def _why(evaluated, comparison, i) -> str:
        text = windows.explain(evaluated, i)
        failing = failing_criteria(evaluated, i)
        if len(failing) > 1:  # the explanation names the first; the planner needs them all
            text += "; every criterion broken: " + "; ".join(failing)
        if "over_time_at_sea" in evaluated and bool(evaluated["over_time_at_sea"].values[i]):
            text = (f"not feasible: back after {float(evaluated['time_at_sea'].values[i]):.2f} h "
                    "at sea (speed adaptation), longer than the time at sea allowed; the "
                    "motions alone: " + text)
        prob = comparison.get("probability")
        if prob is not None:
            p = float(prob["probability_of_success"].values[i])
            text += (f" — ensemble: feasible in {p:.0%} of {int(prob.attrs['n_members'])} "
                     "members")
        return text

    def bow_heave_limit_text(self) -> str:
        """The bow-heave limit the rungs give: ``(rungs − 1) × spacing``."""
        sc = self.scenario
        limit = round((sc.rungs - 1) * sc.rung_spacing, 12)
        return f"Bow-heave limit ({sc.rungs} − 1) × {sc.rung_spacing:.2f} m = {limit:.2f} m"

    def summary(self) -> str:
        """Counts of feasible, not feasible and unknown departures (one line)."""
        ev = self.evaluated
        if ev is None:
            return "no results yet"
        feasible = ev["feasible"].values.astype(bool)
        unknown = ev["unknown"].values.astype(bool)
        n = feasible.size
        grid = self.grid
        cells = ""
        if grid is not None:
            # the hours the grid shows: those at which trips depart
            hours = [h for h in grid["hour"].values if h in self.scenario.departure_hours]
            ok = (grid["ok_bow_heave_site"] & grid["ok_msi_max_out"]).sel(
                hour=hours or grid["hour"].values).values
            cells = f"; window grid: {int(ok.sum())} of {ok.size} hours workable (out + site)"
            if grid.attrs.get("speed_rule"):
                cells += f", transits under the speed rule {grid.attrs['speed_rule']}"
        return (f"{int(feasible.sum())} of {n} departures feasible, "
                f"{int((~feasible & ~unknown).sum())} not feasible, {int(unknown.sum())} "
                f"unknown{cells}")

    def go_no_go(self) -> str:
        """The go/no-go of each day (:func:`~owm_panel.app.state.words.day_lines`), one line a
        day, in Markdown; empty before the first results."""
        if self.evaluated is None:
            return ""
        return "  \n".join(f"**{line.split(':', 1)[0]}**:{line.split(':', 1)[1]}"
                           for line in day_lines(self.evaluated,
                                                 zone=site_zone(self.scenario)))

    # --- export ------------------------------------------------------------------------------
    def results(self) -> Results:
        """The current results: trips judged with the current criteria, the live grid."""
        if self._run is None or self.evaluated is None:
            raise ScenarioError("no results yet: run the plan first")
        sc = self._run.scenario
        current = Scenario.from_dict(sc.to_dict(), base_dir=sc.base_dir, source=sc.title)
        current.param.update(**{k: getattr(self.scenario, k) for k in CRITERIA_PARAMETERS})
        trips = self.evaluated.copy()
        trips.attrs["scenario"] = current.to_toml()
        return Results(scenario=current, trips=trips, grid=self.grid)

    def windows_csv(self) -> bytes:
        """The departures table (:func:`departures_table`) as CSV (UTF-8)."""
        table = departures_table(self.results().trips)
        return table.to_csv(index=False, lineterminator="\n").encode("utf-8")

    def grid_csv(self) -> bytes:
        """The window grid (date × hour, values and ok flags) as CSV (UTF-8)."""
        grid = self.results().grid
        if grid is None:
            raise ScenarioError("no window grid in the results")
        names = [n for n in grid.data_vars if grid[n].dims == ("date", "hour")]
        frame = grid[names].to_dataframe().reset_index()
        frame["date"] = pd.DatetimeIndex(frame["date"]).strftime("%Y-%m-%d")
        return frame.to_csv(index=False, lineterminator="\n").encode("utf-8")

    def results_netcdf(self) -> bytes:
        """The current results as the NetCDF file of :meth:`Results.save`."""
        res = self.results()
        with tempfile.TemporaryDirectory(prefix="owm_panel_export_") as tmp:
            path = res.save(Path(tmp) / "results.nc")
            return path.read_bytes()

    # --- map layers --------------------------------------------------------------------------
    def bathymetry(self) -> xr.Dataset | None:
        """The scenario's bathymetry grid (cached per file), None if it cannot be read."""
        if not self.scenario.bathymetry:  # a constant depth (data.depth): no grid to draw
            return None
        try:
            p = self.folder.resolve(self.scenario.path(self.scenario.bathymetry),
                                    what="bathymetry file")
            key = file_key(p)
            return MAP_LAYERS.get_or_compute(
                ("bathymetry", key), lambda: metocean.open_bathymetry(key[0]).load())
        except (OwmError, OSError):
            return None

    def depth_text(self) -> str:
        """"constant depth 20 m" for a scenario of ``data.depth`` (no bathymetry file), else
        empty (the map shows the bathymetry)."""
        depth = self.scenario.depth
        return "" if depth is None else f"constant depth {depth:g} m"

    def assumed(self) -> str:
        """What the last run assumed rather than read (the results' ``filled`` attribute), in
        words (:func:`~owm_panel.app.state.new_plan.assumed_words`); empty when nothing."""
        filled = "" if self.evaluated is None else self.evaluated.attrs.get("filled", "")
        return assumed_words(filled)

    def coastline(self):
        """Land polygons of the shipped coastline (see :func:`read_coastline`)."""
        return read_coastline(COASTLINE)

    @property
    def last_run(self) -> Results | None:
        """The output of the last successful run."""
        return self._run


async def in_worker(plan: PlanState, fn):
    """``fn(progress)`` in a worker thread under the session's run flag: the Run button is
    disabled and the progress bar moves meanwhile; a plan change made during it starts the run
    it asked for afterwards. Returns ``fn``'s result (exceptions propagate)."""
    plan.param.update(running=True, progress=0)
    try:
        return await asyncio.to_thread(fn, plan._progress)
    finally:
        plan.param.update(running=False, progress=100)
        if plan._rerun and plan.auto_run:
            await plan.run()
