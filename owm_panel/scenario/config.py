"""The scenario as plain data: every input of a planning run and its TOML file.

A :class:`Scenario` is a ``param.Parameterized`` (no Panel import; the app edits its parameters)
holding the data files, the vessel, the route, the schedule, the criteria and the engine
options, each with its unit and allowed range. It loads and saves a TOML file whose sections
mirror those groups; relative paths in the file are relative to the file's folder. It holds no
cache and runs nothing: :func:`owm_panel.scenario.runner.run` runs it.
"""

from __future__ import annotations

import datetime as dt
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import param
import tomli_w

from .. import files, windows
from ..errors import OwmError, ScenarioError
from ..local_time import zone_info
from ..response import BOW_STATISTICS
from ..route import Route
from ..trips import SpeedRule

__all__ = ["FIELDS", "MAX_SPEED_KN", "MAX_TIME_STEP_S", "Scenario"]

#: Fastest leg speed a crew transfer vessel sails [kn] (the fastest CTVs: about 40 kn).
MAX_SPEED_KN = 45.0

#: Coarsest time step [s]: a coarser one skips the legs' motions (at 3,600 s a trip of the
#: forecast sample flips to feasible, its bow heave 0.579 m against 0.623 m at 60 s).
MAX_TIME_STEP_S = 300.0

#: TOML key → (parameter name, unit shown in messages).
FIELDS = {
    "name": ("title", ""),
    "data.metocean": ("metocean", "path(s)"),
    "data.bathymetry": ("bathymetry", "path"),
    "data.depth": ("depth", "m, a constant depth when there is no bathymetry file"),
    "data.fill": ("fill", "{ variable = value }, e.g. { water_level = 0.0, current_speed = 0.0 }"),
    "data.vessel": ("vessel", "path"),
    "data.vessels": ("vessels", "paths, one per vessel of a fleet"),
    "data.ensemble_members": ("ensemble_members", "members; 0 = deterministic"),
    "data.ensemble_seed": ("ensemble_seed", ""),
    "route.out": ("route_out", "[[lon °E, lat °N, speed kn], …]"),
    "route.back": ("route_back", "[[lon °E, lat °N, speed kn], …]"),
    "route.back_speed_kn": ("back_speed_kn", "kn"),
    "route.landings": ("landings", "°, ladder orientation"),
    "route.alternatives": ("route_alternatives", "[[[lon, lat, speed kn], …], …]"),
    "schedule.start": ("start", "date"),
    "schedule.end": ("end", "date"),
    "schedule.departure_hours": ("departure_hours", "h UTC"),
    "schedule.working_hours": ("working_hours", "[first, last] h UTC"),
    "schedule.operation_hours": ("operation_hours", "h"),
    "schedule.max_time_at_sea_hours": ("max_time_at_sea_hours", "h"),
    "schedule.time_step_s": ("time_step_s", "s"),
    "schedule.time_zone": ("time_zone", "IANA time-zone name"),
    "criteria.msi_sail_out": ("msi_sail_out_limit", "%"),
    "criteria.msi_sail_in": ("msi_sail_in_limit", "%"),
    "criteria.rung_spacing": ("rung_spacing", "m"),
    "criteria.rungs": ("rungs", ""),
    "criteria.require_sail_in": ("require_sail_in", ""),
    "criteria.bow_statistic": ("bow_statistic", ", ".join(BOW_STATISTICS)),
    "criteria.transfer_s": ("transfer_duration_s", "s"),
    "adaptation.target": ("adapt_target", ""),
    "adaptation.limit": ("adapt_limit", "% (msi) or m/s^1.5 (msdv)"),
    "adaptation.floor_kn": ("adapt_floor_kn", "kn"),
    "adaptation.levels": ("adapt_levels", ""),
    "adaptation.phases": ("adapt_phases", ""),
    "engine.name": ("engine", ""),
    "engine.msi_measure": ("msi_measure", ""),
    "engine.msi_point": ("msi_point", ""),
    "engine.gamma": ("gamma", ""),
    "farm.layout": ("farm_layout", "path of a CSV with longitude, latitude columns"),
    "farm.sites": ("farm_sites", "site ids of the layout"),
    "farm.speed_kn": ("farm_speed_kn", "kn"),
}


class Scenario(param.Parameterized):
    """Every input of a planning run (see the module docstring and ``FIELDS`` for the file)."""

    title = param.String(default="scenario", doc="Label of the scenario")
    base_dir = param.String(default=".", doc="Folder relative paths are resolved against",
                            precedence=-1)  # fmt: skip
    metocean = param.List(default=[], item_type=str, doc="Metocean file(s), merged on read")
    bathymetry = param.String(default="", doc="Bathymetry grid file")
    vessel = param.String(default="", doc="RAO database file of the vessel")
    depth = param.Number(default=None, allow_None=True, bounds=(0.0, 10000.0),
                         inclusive_bounds=(False, True), doc=(
        "Constant still-water depth instead of a bathymetry file (a point series far from "
        "the coast); not with data.bathymetry [m]"))
    fill = param.Dict(default={}, doc=(
        "Constant values for variables no metocean file gives, as open_metocean(fill=): "
        "recorded in the results' 'filled' attribute"))
    ensemble_members = param.Integer(default=0, bounds=(0, 200), doc=(
        "Synthetic ensemble of perturbed members made from a deterministic forecast "
        "(owm_panel.synthetic.forecast_ensemble); 0 runs the data as they are"))
    ensemble_seed = param.Integer(default=1, bounds=(0, None), doc="Seed of the ensemble")
    route_out = param.List(default=[], doc="Port → site waypoints [lon °E, lat °N, speed kn]")
    route_back = param.List(default=[], doc="Site → port waypoints; empty: the same track back")
    route_alternatives = param.List(default=[], doc=(
        "Other candidate port → site routes (same form as route.out) for the route choice"))
    back_speed_kn = param.Number(default=21.0, bounds=(0.5, MAX_SPEED_KN), allow_None=True,
                                 doc="Speed over ground back on the same track [kn]")
    landings = param.List(default=[180.0], item_type=(int, float),
                          doc="Boat-landing orientations (the direction the ladder faces) [°]")
    start = param.CalendarDate(default=dt.date(2018, 11, 18), doc="First day [UTC]")
    end = param.CalendarDate(default=dt.date(2018, 11, 22), doc="Last day (inclusive) [UTC]")
    departure_hours = param.List(default=[6, 7, 8, 9, 10, 11, 12], item_type=(int, float),
                                 doc="Departure times from the port [h UTC]")
    working_hours = param.Range(default=(6.0, 20.0), bounds=(0.0, 24.0),
                                doc="Hours in which departures and the window grid lie [h UTC]")
    operation_hours = param.Number(default=6.0, bounds=(0.0, 24.0), doc="Work at the site [h]")
    max_time_at_sea_hours = param.Number(default=9.0, bounds=(0.5, 24.0),
                                         doc="Longest allowed trip [h]")
    # coarser than 5 min misses the motions of a trip's legs (docs/input_checks.md)
    time_step_s = param.Number(default=60.0, bounds=(1.0, MAX_TIME_STEP_S), doc="Time step [s]")
    time_zone = param.String(default=None, allow_None=True, doc=(
        "The site's time zone (IANA name), shown beside UTC; None: the port's zone "
        "(owm_panel.local_time). Display only: every time stays UTC"))
    msi_sail_out_limit = param.Number(default=25.0, bounds=(0.0, 100.0), inclusive_bounds=(
        False, True), doc="Sail-out MSI limit [%]")
    msi_sail_in_limit = param.Number(default=50.0, bounds=(0.0, 100.0), inclusive_bounds=(
        False, True), doc="Sail-in MSI limit [%]")
    rung_spacing = param.Number(default=0.20, bounds=(0.05, 1.0), doc="Ladder rung spacing [m]")
    rungs = param.Integer(default=4, bounds=(2, 20),
                          doc="Rungs the bow may cover; limit = (rungs − 1) × spacing")
    require_sail_in = param.Boolean(default=True, doc="The sail-in criterion is required")
    bow_statistic = param.Selector(default="significant_amplitude", objects=list(BOW_STATISTICS),
                                   doc=("Bow heave judged against the ladder limit: 2√m0 (the "
                                        "seed), 4√m0, or the expected largest travel of one "
                                        "transfer (docs/physics.md)"))
    transfer_duration_s = param.Number(default=60.0, bounds=(1.0, 3600.0),
                                       doc="Duration of one transfer (expected_maximum) [s]")
    adapt_target = param.Selector(default="none", objects=["none", "msi", "msdv"], doc=(
        "Speed adaptation: slow down while the MSI (or the projected MSDV) would exceed the "
        "target; 'none' sails the planned speeds (the seed)"))
    adapt_limit = param.Number(default=25.0, bounds=(0.0, None), inclusive_bounds=(False, True),
                               doc="Comfort target of the speed rule [% or m/s^1.5]")
    adapt_floor_kn = param.Number(default=8.0, bounds=(0.5, 60.0),
                                  doc="Lowest speed the rule may choose [kn]")
    adapt_levels = param.Integer(default=6, bounds=(2, 50), doc="Candidate speeds per step")
    adapt_phases = param.List(default=["sail-out"], item_type=str,
                              doc="Transits the rule applies to: sail-out, sail-in")
    engine = param.Selector(default="cached", objects=["cached", "direct"], doc="Engine")
    msi_measure = param.Selector(default="mean_abs", objects=["mean_abs", "rms", "seed"],
                                 doc="MSI acceleration measure; 'seed' reproduces the paper")
    msi_point = param.Selector(default="heave", objects=["heave", "seat"],
                               doc="Where the MSI is evaluated: reference point or seat")
    gamma = param.Number(default=3.3, bounds=(1.0, 10.0), doc="JONSWAP peak enhancement γ")
    # farms and fleets (owm_panel.runs): None keeps the single site and vessel
    vessels = param.List(default=None, item_type=str, allow_None=True,
                         doc="RAO files of a fleet; results gain a vessel dim (owm_panel.runs)")
    farm_layout = param.String(default=None, allow_None=True, doc=(
        "Farm layout CSV (longitude, latitude columns): every turbine is a site, reached by "
        "route.out (ending at the farm) plus the in-farm leg; results gain a site dim"))
    farm_sites = param.List(default=None, item_type=str, allow_None=True,
                            doc="Site ids of the layout to visit (default: every turbine)")
    farm_speed_kn = param.Number(default=None, bounds=(0.5, 60.0), allow_None=True,
                                 doc="Speed of the in-farm leg (default: the last leg's) [kn]")

    # --- file I/O -----------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path):
        """Read a scenario file; errors name the file, the key, the value and what is expected."""
        path = Path(path)
        try:
            raw = tomllib.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ScenarioError(f"scenario file '{path}' does not exist") from None
        except IsADirectoryError:
            raise ScenarioError(f"scenario file '{path}' is a folder; expected a scenario TOML "
                                "file") from None
        except OSError as exc:
            raise ScenarioError(f"scenario file '{path}' cannot be read ({exc.strerror}); "
                                "expected a readable TOML file") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario file '{path}' is not valid TOML: {exc}") from None
        return cls.from_dict(raw, base_dir=path.parent, source=str(path))

    @classmethod
    def from_dict(cls, raw, *, base_dir=".", source="<scenario>"):
        flat = {}

        def walk(d, prefix):
            for k, v in d.items():
                key = f"{prefix}{k}"
                if key == "data.fill":  # a table of values, not a section
                    flat[key] = v
                elif isinstance(v, dict):
                    walk(v, key + ".")
                else:
                    flat[key] = v

        walk(raw, "")
        values = {"base_dir": str(Path(base_dir).resolve())}
        for key, v in flat.items():
            if key not in FIELDS:
                close = [k for k in FIELDS if k.split(".")[-1] == key.split(".")[-1]]
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise ScenarioError(
                    f"scenario '{source}': unknown key '{key}'{hint}; expected one of "
                    f"{', '.join(FIELDS)}"
                )
            name = FIELDS[key][0]
            if name == "metocean" and isinstance(v, str):
                v = [v]
            if name == "fill":
                v = _fill_values(v, source)
            if name in ("start", "end") and isinstance(v, str):
                try:
                    v = dt.date.fromisoformat(v)
                except ValueError:
                    raise ScenarioError(
                        f"scenario '{source}': '{key}' = {v!r}; expected a date YYYY-MM-DD"
                    ) from None
            if name == "working_hours" and isinstance(v, list) and all(
                    isinstance(x, int | float) and not isinstance(x, bool) for x in v):
                v = tuple(float(x) for x in v)  # anything else is refused below, by key
            values[name] = v
        sc = cls(base_dir=values.pop("base_dir"))
        keys = {name: key for key, (name, _) in FIELDS.items()}
        for name, v in values.items():
            try:
                setattr(sc, name, v)
            except (ValueError, TypeError):
                key = keys[name]
                raise ScenarioError(
                    f"scenario '{source}': '{key}' = {v!r}; expected "
                    f"{_expected(sc.param[name], FIELDS[key][1])}"
                ) from None
        sc.validate(source=source)
        return sc

    def to_dict(self):
        out: dict = {}
        for key, (name, _) in FIELDS.items():
            v = getattr(self, name)
            if v is None or (isinstance(v, list) and not v and name == "route_back"):
                continue
            if (name == "fill" and not v) or (name == "bathymetry" and not v and self.depth):
                continue  # absent as in the files written before these keys
            if isinstance(v, dt.date):
                v = v.isoformat()
            if isinstance(v, tuple):
                v = list(v)
            node = out
            *parents, leaf = key.split(".")
            for p in parents:
                node = node.setdefault(p, {})
            node[leaf] = v
        return out

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def save(self, path):
        """Write the scenario as TOML, atomically."""
        return files.write_text(path, self.to_toml())

    # --- validation ---------------------------------------------------------------------
    def validate(self, *, source="<scenario>"):
        """Check what ``param`` bounds cannot: routes, schedule, file names."""
        def fail(key, msg):
            raise ScenarioError(f"scenario '{source}': '{key}' {msg}")

        if not self.metocean:
            fail("data.metocean", "is empty; expected at least one metocean file")
        if self.bathymetry and self.depth is not None:
            fail("data.depth", f"= {self.depth:g} m and data.bathymetry = '{self.bathymetry}' "
                               "are both given; expected one of them (a constant depth or a "
                               "bathymetry file)")
        if not self.bathymetry and self.depth is None:
            fail("data.bathymetry", "is empty; expected a bathymetry file path, or data.depth = "
                                    "a constant depth [m] for a point series")
        if not self.vessel and not self.vessels:
            fail("data.vessel", "is empty; expected a file path")
        _fill_values(self.fill, source)
        for key, name in (("route.out", "route_out"), ("route.back", "route_back")):
            pts = getattr(self, name)
            for i, p in enumerate(pts):
                if not (isinstance(p, list | tuple) and len(p) == 3
                        and all(isinstance(x, int | float) for x in p)):
                    fail(key, f"point {i} = {p!r}; expected [lon °E, lat °N, speed kn]")
        for key, pts in (("route.out", self.route_out), ("route.back", self.route_back)):
            for i, p in enumerate(pts):
                if p[2] > MAX_SPEED_KN:
                    fail(key, f"point {i} speed = {p[2]!r} kn; expected at most {MAX_SPEED_KN:g} "
                              "kn (a crew transfer vessel's top speed; a unit error?)")
        if len(self.route_out) < 2:
            fail("route.out", f"has {len(self.route_out)} point(s); expected at least 2 "
                              "(port, …, site)")
        try:
            self.routes()
        except OwmError as exc:
            fail("route", f"is invalid: {exc}")
        if self.end < self.start:
            fail("schedule.end", f"= {self.end} is before schedule.start = {self.start}")
        lo, hi = self.working_hours
        if not self.departure_hours:
            fail("schedule.departure_hours", "is empty; expected at least one hour [h UTC]")
        seen = set()
        for h in self.departure_hours:
            if h in seen:
                fail("schedule.departure_hours",
                     f"contains {h!r} twice; expected each departure hour once")
            seen.add(h)
            if not (lo <= h <= hi):
                fail("schedule.departure_hours",
                     f"contains {h}, outside the working hours {lo:g}–{hi:g} h UTC")
        out, back = self.routes()
        total = (out.duration + back.duration) / 3600.0 + self.operation_hours
        if total > self.max_time_at_sea_hours + 1e-9:
            fail("schedule.operation_hours",
                 f"= {self.operation_hours:g} h makes a trip of {total:.2f} h (sail-out "
                 f"{out.duration / 3600:.2f} h + work + sail-in {back.duration / 3600:.2f} h), "
                 f"longer than schedule.max_time_at_sea_hours = {self.max_time_at_sea_hours:g} h")
        for o in self.landings:
            if not (0.0 <= float(o) < 360.0):
                fail("route.landings", f"contains {o}; expected orientations in [0, 360) °")
        if not self.landings:
            fail("route.landings", "is empty; expected at least one orientation [°]")
        try:
            self.speed_rule()
        except OwmError as exc:
            fail("adaptation", f"is invalid: {exc}")
        if self.time_zone is not None:
            try:
                zone_info(self.time_zone)
            except ValueError:
                fail("schedule.time_zone", f"= {self.time_zone!r}; expected an IANA time-zone "
                                           "name, e.g. 'Europe/Copenhagen' or 'UTC'")

    # --- derived inputs -----------------------------------------------------------------
    def path(self, p) -> Path:
        q = Path(p)
        return q if q.is_absolute() else Path(self.base_dir) / q

    def routes(self):
        out = Route.from_points(self.route_out, name="sail-out")
        if self.route_back:
            back = Route.from_points(self.route_back, name="sail-in")
        else:
            back = out.reversed(speeds_kn=self.back_speed_kn, name="sail-in")
        return out, back

    def criteria(self) -> windows.Criteria:
        return windows.Criteria(
            msi_sail_out_limit=self.msi_sail_out_limit, msi_sail_in_limit=self.msi_sail_in_limit,
            rung_spacing=self.rung_spacing, rungs=self.rungs,
            require_sail_in=self.require_sail_in,
        )

    def departures(self) -> np.ndarray:
        days = pd.date_range(self.start, self.end, freq="1D")
        hours = np.asarray(sorted(self.departure_hours), dtype=float)
        dep = (days.values[:, None] + (hours * 3600e9).astype("timedelta64[ns]")).ravel()
        return dep.astype("datetime64[ns]")

    def window_hours(self) -> np.ndarray:
        lo, hi = self.working_hours
        return np.arange(np.ceil(lo), np.floor(hi) + 1).astype(int)

    def speed_rule(self):
        """The scenario's :class:`~owm_panel.trips.SpeedRule`, or None without adaptation."""
        if self.adapt_target == "none":
            return None
        return SpeedRule(target=self.adapt_target, limit=self.adapt_limit,
                         floor_kn=self.adapt_floor_kn, levels=self.adapt_levels,
                         phases=tuple(self.adapt_phases))  # fmt: skip

    #: Fields that never change the response of one state (time, position, course, speed):
    #: the plan around the states. Every other field is part of :meth:`physics_key`.
    PLAN_FIELDS = ("title", "route_out", "route_back", "route_alternatives", "back_speed_kn",
                   "landings", "start", "end", "departure_hours", "working_hours",
                   "operation_hours", "max_time_at_sea_hours", "time_step_s", "time_zone",
                   "msi_sail_out_limit", "msi_sail_in_limit", "rung_spacing", "rungs",
                   "require_sail_in", "adapt_target", "adapt_limit", "adapt_floor_kn",
                   "adapt_levels", "adapt_phases", "farm_layout", "farm_sites", "farm_speed_kn")

    def physics_key(self) -> tuple:
        """What decides the response of a single state: every field but :attr:`PLAN_FIELDS`
        and the identity (path, size, modification time) of every file read. Runs with equal
        keys may share a :class:`~owm_panel.trips.StateMemo`; a field added later is in the
        key unless listed in :attr:`PLAN_FIELDS` (a memo missed, never a wrong state)."""
        kept = tuple((key, repr(getattr(self, name))) for key, (name, _) in FIELDS.items()
                     if name not in self.PLAN_FIELDS)
        paths = [*self.metocean, *([self.bathymetry] if self.bathymetry else []), self.vessel,
                 *(self.vessels or [])]
        return kept, files.files_key(self.path(p) for p in paths)


def _fill_values(values, source) -> dict:
    """``data.fill`` checked: standard variable names and finite numbers (one-line errors)."""
    from ..metocean import STANDARD_VARIABLES

    if not isinstance(values, dict):
        raise ScenarioError(f"scenario '{source}': 'data.fill' = {values!r}; expected a table "
                            "such as { water_level = 0.0, current_speed = 0.0 }")
    out = {}
    for k, v in values.items():
        if k not in STANDARD_VARIABLES:
            raise ScenarioError(f"scenario '{source}': 'data.fill.{k}' is not a metocean "
                                f"variable; expected one of {', '.join(STANDARD_VARIABLES)}")
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
            raise ScenarioError(f"scenario '{source}': 'data.fill.{k}' = {v!r}; expected a "
                                "finite number in the variable's unit")
        if (k.endswith("_speed") or k.startswith(("hs_", "tp_"))) and v < 0:
            raise ScenarioError(f"scenario '{source}': 'data.fill.{k}' = {v!r}; expected a "
                                "value ≥ 0")
        if k.endswith("_dir") and not 0 <= v < 360:
            raise ScenarioError(f"scenario '{source}': 'data.fill.{k}' = {v!r}; expected a "
                                "direction in [0, 360) °")
        out[k] = float(v)
    return out


def _expected(p, unit):
    """What a parameter accepts, in words, for an error message."""
    u = f" [{unit}]" if unit and not unit.startswith("[") else (f" {unit}" if unit else "")
    if isinstance(p, param.Selector):
        return "one of " + ", ".join(repr(o) for o in p.objects)
    if isinstance(p, param.Boolean):
        return "true or false"
    if isinstance(p, param.Integer | param.Number) and p.bounds:
        lo, hi = p.bounds
        inc = getattr(p, "inclusive_bounds", (True, True))
        kind = "an integer" if isinstance(p, param.Integer) else "a number"
        if hi is None or lo is None:  # a one-sided bound, e.g. a seed ≥ 0
            return f"{kind} {'≥' if hi is None else '≤'} {lo if hi is None else hi:g}{u}"
        return f"{kind} in {'[' if inc[0] else '('}{lo:g}, {hi:g}{']' if inc[1] else ')'}{u}"
    if isinstance(p, param.Range):
        lo, hi = p.bounds
        return f"{unit or '[first, last]'} within [{lo:g}, {hi:g}]"
    if isinstance(p, param.List):
        return f"a list{u}"
    if isinstance(p, param.CalendarDate):
        return "a date YYYY-MM-DD"
    return f"a {type(p).__name__.lower()}{u}"

