"""The files a session may read: the data folder and the shipped samples
(:class:`DataFolder`), the kinds of the files it lists and the map's coastline and bathymetry
layers.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from ... import metocean, netcdf
from ...caching import BoundedCache
from ...errors import DataFileError, ScenarioError
from ...files import file_key
from ...scenario import (
    Scenario,
)

#: The shipped sample folder (read-only, always readable besides the data folder).
SAMPLE_DIR = Path(__file__).resolve().parents[3] / "sample_data"
#: What the app opens with no argument: the Horns Rev 3 forecast with the demo CTV.
DEFAULT_SCENARIO = SAMPLE_DIR / "horns_rev3_forecast.toml"
#: Land polygons of the shipped domain (GeoJSON), drawn on the map.
COASTLINE = SAMPLE_DIR / "coastline.geojson"
#: Largest scenario upload accepted; a scenario file is a few kB. [bytes]
MAX_UPLOAD_BYTES = 256 * 1024
#: Largest metocean upload accepted (the new plan's card): a point series of a year or a small
#: grid; base64 in one websocket message, it stays under the server's message limit (16 ×
#: MAX_UPLOAD_BYTES). Larger files belong in the data folder. [bytes]
MAX_DATA_UPLOAD_BYTES = 8 * MAX_UPLOAD_BYTES
#: The scenario's file fields: (TOML key, parameter name).
FILE_FIELDS = (("data.metocean", "metocean"), ("data.bathymetry", "bathymetry"),
                ("data.vessel", "vessel"))
#: Further file fields, checked like those (empty unless the scenario is a farm or a fleet).
MORE_FILE_FIELDS = (("data.vessels", "vessels"), ("farm.layout", "farm_layout"))
_VESSEL_SUFFIXES = (".nc", ".re1", ".csv")
_DATA_SUFFIXES = (".nc", ".csv")


# --------------------------------------------------------------------------------------------
# Files: the data folder
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DataFolder:
    """The folders a session may read: the configured data folder and the shipped samples.

    Parameters
    ----------
    root : path
        The configured data folder (``owm-panel serve --data-dir``); the shipped
        ``sample_data/`` folder when omitted.
    uploads : path, optional
        The session's own temporary folder of uploaded data files (readable, labelled
        ``upload/…``; never the data folder).
    """

    root: Path = SAMPLE_DIR
    uploads: Path | None = None

    def __post_init__(self):
        root = Path(self.root).expanduser().resolve()
        if not root.is_dir():
            raise DataFileError(f"data folder '{self.root}' does not exist; expected a folder")
        object.__setattr__(self, "root", root)
        if self.uploads is not None:
            object.__setattr__(self, "uploads", Path(self.uploads).resolve())

    @property
    def roots(self) -> tuple[Path, ...]:
        """Readable folders, the data folder first (then the samples and the uploads)."""
        base = (self.root,) if self.root == SAMPLE_DIR.resolve() else (
            self.root, SAMPLE_DIR.resolve())
        return base if self.uploads is None else (*base, self.uploads)

    def _tag(self, root: Path) -> str:
        return ("samples" if root == SAMPLE_DIR.resolve() else
                "upload" if root == self.uploads else "data")

    def label(self, path) -> str:
        """Short name of a readable file: ``samples/…``, ``data/…`` or ``upload/…``."""
        path = Path(path).resolve()
        for root in self.roots:
            if path.is_relative_to(root):
                return f"{self._tag(root)}/{path.relative_to(root).as_posix()}"
        return path.name

    def resolve(self, name, *, what="file", base=None) -> Path:
        """The real path of ``name`` if it lies inside a readable folder, else an error.

        Relative names resolve against ``base`` (default: the data folder); ``..`` and symlinks
        are resolved first, so neither can lead outside.
        """
        raw = Path(str(name)).expanduser()
        candidate = raw if raw.is_absolute() else Path(base or self.root) / raw
        real = candidate.resolve()
        if not any(real.is_relative_to(r) for r in self.roots):
            # the resolved path is not shown: it would tell the server's folders (and, through
            # /proc/self, its working directory and PID)
            raise DataFileError(
                f"{what} '{name}' lies outside the data folder; expected a file under the data "
                "folder or the shipped samples")
        return real

    def redact(self, text: str) -> str:
        """``text`` with the readable folders' paths written as ``data/`` and ``samples/``
        (messages shown to a session name no server path)."""
        for root in sorted(self.roots, key=lambda r: -len(str(r))):
            tag = self._tag(root)
            text = text.replace(f"{root}/", f"{tag}/").replace(str(root), tag)
        return text

    def files(self, suffixes, *, limit=500) -> list[Path]:
        """Readable files with one of ``suffixes``, sorted by label (hidden files skipped; at
        most ``limit`` per folder, so that a huge folder cannot stall a session)."""
        found = {}
        for root in self.roots:
            for p in itertools.islice(root.rglob("*"), 20 * limit):
                if len(found) >= limit * len(self.roots):
                    break
                rel = p.relative_to(root)
                if (p.suffix.lower() in suffixes and p.is_file()
                        and not any(part.startswith(".") for part in rel.parts)):
                    try:
                        found[self.label(self.resolve(p))] = p.resolve()
                    except DataFileError:  # a symlink pointing outside: not offered
                        continue
        return [found[k] for k in sorted(found)]

    def catalogue(self) -> dict[str, dict[str, str]]:
        """Readable files by kind: ``scenario``, ``metocean``, ``bathymetry``, ``vessel``;
        each ``{label: path}``. NetCDF files are sorted by their variables (header only)."""
        out = {"scenario": {}, "metocean": {}, "bathymetry": {}, "vessel": {}}
        for p in self.files((".toml",)):
            out["scenario"][self.label(p)] = str(p)
        data = self.files(tuple(set(_VESSEL_SUFFIXES) | set(_DATA_SUFFIXES)))
        # every header's crash guard in one child process, not one child per file (a child
        # per file makes a folder of many files slow to list); each file waits for its own
        metocean.probe_many(data)  # files without an HDF5 signature need no probe
        for p in data:
            key = file_key(p)
            kind = _FILE_KINDS.get_or_compute(key, partial(_file_kind, key[0]))
            if kind in out:
                out[kind][self.label(p)] = str(p)
        return out

    def check_scenario(self, scenario: Scenario, *, source: str) -> None:
        """Raise if a file named by ``scenario`` lies outside the readable folders, or if the
        scenario is a farm or a fleet (the app shows one site and one vessel)."""
        for key, name in (*FILE_FIELDS, *MORE_FILE_FIELDS):
            values = getattr(scenario, name, None)
            for v in values if isinstance(values, list) else [values] if values else []:
                try:
                    self.resolve(v, what=f"scenario '{source}': '{key}'", base=scenario.base_dir)
                except DataFileError as exc:
                    raise ScenarioError(str(exc)) from None
        for key, name, what in (("farm.layout", "farm_layout", "a farm of turbines"),
                                ("data.vessels", "vessels", "a fleet of vessels")):
            if getattr(scenario, name, None):
                raise ScenarioError(
                    f"scenario '{source}': '{key}' makes it {what}; expected a scenario of one "
                    "site and one vessel in the app (run farms and fleets with owm-panel run "
                    "--out, which gives every site and vessel)")


#: What each data file holds, by its :func:`~owm_panel.files.file_key`.
_FILE_KINDS = BoundedCache(256, name="data file kinds")
#: Coastline polygons and bathymetry grids read for the map, by file key.
MAP_LAYERS = BoundedCache(8, name="map layers")


def _file_kind(path: str) -> str:
    """What a data file holds, from its header."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".re1":
        return "vessel"
    if suffix == ".csv":
        with open(p, encoding="utf-8", errors="replace") as f:
            head = f.read(4096).lower()
        return "vessel" if {"dof", "amplitude", "phase"} <= set(
            c.strip() for c in head.replace("\n", ",").split(",")) else "metocean"
    try:
        import netCDF4

        # a corrupt HDF5 file would crash the server: probed in a child process first
        metocean.probe_netcdf(p, kind="data")
        # netCDF-C and HDF5 are not thread-safe: hold the locks xarray's netCDF4 backend holds
        # for its own calls (runs of other sessions read in worker threads meanwhile)
        with netcdf.LOCK, netCDF4.Dataset(p) as nc:
            names = set(nc.variables)
            schema = getattr(nc, "owm_panel_schema", "")
    except (OSError, RuntimeError, DataFileError):
        return "unreadable"
    if "rao_real" in names or {"added_mass", "excitation_force"} <= names:
        return "vessel"
    if schema.startswith("bathymetry") or "elevation" in names:
        return "bathymetry"
    if schema.startswith("trips"):
        return "results"
    return "metocean"


def _coastline(path: str):
    with open(path, encoding="utf-8") as f:
        raw = json.load(f)
    polygons = []
    for feature in raw.get("features", []):
        geom = feature.get("geometry") or {}
        parts = ([geom.get("coordinates", [])] if geom.get("type") == "Polygon"
                 else geom.get("coordinates", []) if geom.get("type") == "MultiPolygon" else [])
        for rings in parts:
            if rings:
                polygons.append([np.asarray(r, dtype=float)[:, :2] for r in rings])
    return polygons


def read_coastline(path=COASTLINE) -> list[list[np.ndarray]]:
    """Land polygons of a GeoJSON file: a list of polygons, each ``[outer, *holes]`` of
    (n, 2) arrays of (lon, lat) [°E, °N]."""
    p = Path(path)
    try:
        key = file_key(p)
        return MAP_LAYERS.get_or_compute(("coastline", key), lambda: _coastline(key[0]))
    except (OSError, ValueError) as exc:
        raise DataFileError(f"coastline file '{p}' cannot be read ({exc}); expected GeoJSON "
                            "polygons") from None
