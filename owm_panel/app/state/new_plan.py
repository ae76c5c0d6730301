"""A new plan from the data card (:class:`NewPlanState`): metocean file(s), a port and a site,
the plan of :func:`owm_panel.scenario.new_scenario`, as ``owm-panel new`` makes it.

The files come from the data folder's choosers or are uploaded; an upload is written only into
the session's own temporary folder (removed with the session), never into the data folder. The
plan made replaces the session's scenario and runs; its TOML text is offered as a download and
written nowhere. :func:`assumed_words` says, in words, what a run assumed (the results'
``filled`` attribute).
"""

from __future__ import annotations

import asyncio
import dataclasses
import re
import tempfile
from pathlib import Path

import param

from ... import files
from ...errors import DataFileError, InputError, OwmError
from ...nomenclature import quantity
from ...scenario import new_scenario
from ...scenario.new import DEMO_VESSEL
from .data import MAX_DATA_UPLOAD_BYTES

__all__ = ["NewPlanState", "assumed_words", "finding_words", "parse_point"]

_UPLOAD_SUFFIXES = (".nc", ".csv")
#: A constant depth's note in the results' ``filled`` attribute.
_DEPTH_NOTE = re.compile(r"depth = ([0-9.eE+-]+) m everywhere")


def parse_point(text: str, what: str) -> tuple[float, float]:
    """``"lon,lat"`` [°E, °N] as two floats; a one-line error naming ``what`` otherwise."""
    parts = [p for p in re.split(r"[,\s;]+", str(text or "").strip()) if p]
    try:
        lon, lat = (float(p) for p in parts)
    except ValueError:
        raise InputError(f"{what} = '{text}'; expected LON,LAT in degrees (e.g. 0.850,52.973), "
                         "or click it on the map") from None
    return lon, lat


def _value_words(name: str, value: str) -> str:
    try:
        q = quantity(name)
    except (KeyError, ValueError):
        return f"{name} = {value}"
    unit = {"m s-1": " m/s", "degree": "°", "m": " m"}.get(q.units, f" {q.units}")
    words = re.sub(r"\s*\[.*\]$", "", q.label).replace(" dir", " direction").lower()
    return f"{words} {float(value):g}{unit}"


def assumed_words(filled: str) -> str:
    """What a run assumed rather than read (the results' ``filled`` attribute), in words: e.g.
    "water level 0 m; current 0 m/s; a constant depth of 20 m along the whole route (no
    bathymetry file)". Empty when the run assumed nothing."""
    words = []
    for part in (p.strip() for p in str(filled or "").split(";")):
        depth = _DEPTH_NOTE.match(part)
        if depth:
            words.append(f"a constant depth of {float(depth.group(1)):g} m along the whole "
                         "route (no bathymetry file)")
        elif "=" in part:
            name, value = (s.strip() for s in part.split("=", 1))
            try:
                words.append(_value_words(name, value))
            except ValueError:
                words.append(part)
        elif part:
            words.append(part)
    return "; ".join(words)


def finding_words(line: str) -> str:
    """One finding of :func:`~owm_panel.scenario.new_scenario` as the card shows it."""
    filled = re.match(r"filled (\w+) = ([^:]+): (.*)", line)
    if filled:  # "filled water_level = 0: why" → "Assumed water level 0 m: why"
        return f"Assumed {_value_words(filled.group(1), filled.group(2))}: {filled.group(3)}"
    for head, say in (("route: ", "Route: "), ("period: ", "Period: "), ("farm: ", "Farm: ")):
        if line.startswith(head):
            return say + line[len(head):]
    if line.startswith("the series' point"):
        return "The file's " + line[len("the series' "):]
    return f"File {line}"


class NewPlanState(param.Parameterized):
    """The data card's new plan for one session (:class:`~owm_panel.app.state.PlanState`).

    Parameters
    ----------
    plan : PlanState
        The session whose scenario a new plan replaces (and whose data folder it reads).
    """

    metocean_files = param.ListSelector(default=[], objects=[], label="Metocean file(s)",
                                        doc="From the data folder, or uploaded")
    vessel_file = param.Selector(default=None, objects=[], allow_None=True,
                                 check_on_set=False, label="Vessel (RAO file)")
    bathymetry_file = param.Selector(default=None, objects=[], allow_None=True,
                                     check_on_set=False,
                                     label="Bathymetry (none: the constant depth)")
    depth = param.Number(default=20.0, bounds=(0.1, 10000.0), allow_None=True,
                         label="Constant depth [m] (without a bathymetry file)")
    port = param.String(default="", label="Port [lon,lat °]",
                        doc="Where the vessel leaves from; click it on the map")
    site = param.String(default="", label="Site [lon,lat °]",
                        doc="The turbine; click it on the map")
    pick = param.Selector(default="route", objects=["route", "port", "site"],
                          label="A click on the map sets",
                          doc="route: adds a waypoint; port, site: the new plan's point")
    findings = param.List(default=[], doc="What the last new plan found, one line each")
    text = param.String(default="", doc="The last new plan's TOML text (for the download)")
    error = param.String(default="", doc="Why the last new plan (or upload) was refused")
    making = param.Boolean(default=False)

    def __init__(self, plan, **params):
        super().__init__(**params)
        self.plan = plan
        self._uploads = None  # the session's temporary folder, made at the first upload
        self._catalogue()
        route = plan.scenario.route_out
        if route:  # the current route's ends: a new plan of the same trip by default
            self.port = f"{route[0][0]:.5f},{route[0][1]:.5f}"
            self.site = f"{route[-1][0]:.5f},{route[-1][1]:.5f}"

    def _catalogue(self):
        # the session's own choosers' files (the folder is listed once a session)
        def choices(name):  # {label: path}: the labels name no server folder
            parameter = self.plan.param[name]
            names = parameter.names or {self.plan.folder.label(o): o for o in parameter.objects}
            return {k: v for k, v in names.items() if v is not None}

        self.param.metocean_files.objects = choices("metocean_files")
        self.param.bathymetry_file.objects = {"none (constant depth)": None,
                                              **choices("bathymetry_file")}
        vessels = choices("vessel_file")
        if str(DEMO_VESSEL.resolve()) not in vessels.values():
            vessels[self.plan.folder.label(DEMO_VESSEL)] = str(DEMO_VESSEL.resolve())
        self.param.vessel_file.objects = vessels
        if self.vessel_file is None:
            self.vessel_file = str(DEMO_VESSEL.resolve())

    # --- the map ---------------------------------------------------------------------------
    def tap(self, lon: float, lat: float) -> bool:
        """A click on the map at (lon, lat) [°E, °N]: sets the port or the site while
        ``pick`` says so (after the port, the site is asked for next); returns whether the
        click was taken."""
        if self.pick not in ("port", "site"):
            return False
        point = f"{float(lon):.5f},{float(lat):.5f}"
        if self.pick == "port":
            self.param.update(port=point, pick="site", error="")
        else:
            self.param.update(site=point, pick="route", error="")
        return True

    # --- uploads ---------------------------------------------------------------------------
    def upload(self, filename: str, data: bytes) -> bool:
        """Keep an uploaded metocean file in the session's temporary folder (never over a
        file: a taken name gets a number) and choose it; returns whether it was taken, the
        reason of a refusal is in ``error``."""
        name = Path(str(filename or "upload")).name
        try:
            if Path(name).suffix.lower() not in _UPLOAD_SUFFIXES:
                raise DataFileError(f"upload '{name}': expected a metocean file ending in "
                                    f"{' or '.join(_UPLOAD_SUFFIXES)}")
            size = 0 if data is None else len(data)
            if not 0 < size <= MAX_DATA_UPLOAD_BYTES:
                raise DataFileError(
                    f"upload '{name}': {size} bytes; expected 1 to {MAX_DATA_UPLOAD_BYTES} "
                    "bytes (put larger files in the data folder)")
            if self._uploads is None:
                self._uploads = tempfile.TemporaryDirectory(prefix="owm_panel_upload_")
                self.plan.folder = dataclasses.replace(self.plan.folder,
                                                       uploads=Path(self._uploads.name))
            folder = Path(self._uploads.name)
            stem = re.sub(r"[^A-Za-z0-9._-]+", "_", Path(name).stem).strip("._") or "upload"
            target = folder / f"{stem}{Path(name).suffix.lower()}"
            k = 1
            while target.exists():
                target = folder / f"{stem}-{k}{Path(name).suffix.lower()}"
                k += 1
            files.write_bytes(target, bytes(data))
        except OwmError as exc:
            self.error = str(exc)
            return False
        objects = dict(self.param.metocean_files.names)
        objects[self.plan.folder.label(target)] = str(target)
        self.param.metocean_files.objects = objects
        self.param.update(metocean_files=[*self.metocean_files, str(target)], error="")
        return True

    # --- the plan --------------------------------------------------------------------------
    def _build(self):
        """(plan, TOML text for the download, findings) of the chosen files, port and site."""
        folder = self.plan.folder
        if not self.metocean_files:
            raise InputError("new plan: no metocean file; expected a file from the data "
                             "folder or an upload")
        paths = [folder.resolve(p, what="metocean file") for p in self.metocean_files]
        bathymetry = (None if self.bathymetry_file is None else
                      folder.resolve(self.bathymetry_file, what="bathymetry file"))
        if bathymetry is None and self.depth is None:
            raise InputError("new plan: no bathymetry file and no constant depth; expected "
                             "one of them")
        vessel = folder.resolve(self.vessel_file or DEMO_VESSEL, what="vessel file")
        plan = new_scenario(paths, port=parse_point(self.port, "port"),
                            site=parse_point(self.site, "site"), vessel=vessel,
                            bathymetry=bathymetry,
                            depth=None if bathymetry is not None else self.depth,
                            folder=folder.root)
        text, findings = plan.text, [finding_words(f) for f in plan.findings]
        if folder.uploads is not None and any(p.is_relative_to(folder.uploads) for p in paths):
            # the download names an uploaded file by its name: to be kept beside it
            text = text.replace(f"{folder.uploads}/", "")
            findings.append("The downloaded scenario names the uploaded file by its name: keep "
                            "the file beside the scenario file.")
        return plan, text, findings

    def _refused(self, exc) -> bool:
        self.param.update(error=self.plan.folder.redact(str(exc).replace("\n", " ")),
                          findings=[])
        return False

    async def make_and_run(self) -> bool:
        """Make the plan (reading the files in a worker thread), open it in the session and
        run it; returns whether it ran."""
        if self.making or self.plan.running:
            self.error = "new plan: a run is going on; press New plan once it has ended"
            return False
        self.making = True
        try:
            try:
                plan, text, findings = await asyncio.to_thread(self._build)
            except OwmError as exc:
                return self._refused(exc)
            self.param.update(text=text, error="", findings=findings)
            if not self.plan.open_scenario(plan.scenario, label=f"new: {plan.scenario.title}"):
                self.error = self.plan.error
                return False
            return await self.plan.run()
        finally:
            self.making = False

    def download(self) -> bytes:
        """The last new plan's TOML text (UTF-8); empty before one was made."""
        return self.text.encode("utf-8")

    def filename(self) -> str:
        """The download's file name: the plan's title as a file name."""
        title = self.plan.scenario.title if self.text else "new_plan"
        slug = re.sub(r"[^A-Za-z0-9]+", "_", title).strip("_").lower()[:80] or "new_plan"
        return f"{slug}.toml"
