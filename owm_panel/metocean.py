"""Metocean and bathymetry input, and vectorised sampling of both at many points.

The ``metocean`` module turns the files O&M planners already have into the **standard metocean
dataset** of ``docs/conventions.md`` and samples it, with a bathymetry grid, at the (time, lon,
lat) points of many trips at once.

Readers, one per source, each with its ``VARIABLE_MAP`` (source name → name used here), convert
on read and nowhere else:

- :func:`read_cmems` — Copernicus Marine waves (``VHM0_WW, VTM01_WW, VMDR_WW, VHM0_SW1, …,
  VHM0, VTPK, VMDR, VTM02, VTM10``) and physics (``zos, uo, vo``);
- :func:`read_era5` — ERA5 waves and wind (``swh, pp1d, mwd, mwp, shww, mpww, mdww, shts, mpts,
  mdts, u10, v10``), longitude 0–360 and descending latitude;
- :func:`read_nora3` — NORA3 CSV or NetCDF as the ``metocean-api`` package writes them; NORA3
  wave directions are *going-to*;
- :func:`read_owm_panel` — the project's own schema (``owm_panel_schema = "metocean/1"``),
  written by :func:`write_metocean`.

:func:`open_metocean` reads one or several files, detects their format and merges them (waves
from one, wind from another, currents and water level from a third) with the rule stated in its
docstring. :func:`open_bathymetry` reads GEBCO/EMODnet-style grids. :func:`sample` interpolates
both, linearly in time and space, at up to millions of points with precomputed index/weight
arithmetic (no per-point loop, no ``Dataset.interp``), loading only the slab of the grid the
points need.

Conventions (physics reference §1): waves and wind *coming-from*, currents *going-to*, degrees
clockwise from North; SI units; time is UTC without time zone.

References
----------
.. [1] Copernicus Marine, "Product user manual for the Global Ocean Waves Reanalysis
   GLOBAL_MULTIYEAR_WAV_001_032," CMEMS-GLO-PUM-001-032.
.. [2] ECMWF, "Parameter database," https://codes.ecmwf.int/grib/param-db/ (mwp, mpww, mpts:
   "spectral mean wave period obtained using the reciprocal frequency moment", i.e. Tm−1,0;
   mp1: first moment, Tm01; mp2: second moment, Tm02; pp1d: peak period).
.. [3] MET Norway, "NORA3 wave and wind hindcast," https://thredds.met.no; the CSV layout is the
   one of the ``metocean-api`` package (MET-OM/metocean-api).
.. [4] K. Hasselmann et al., "Measurements of wind-wave growth and swell decay during the Joint
   North Sea Wave Project (JONSWAP)," Dtsch. Hydrogr. Z., Reihe A, no. 12, 1973.
"""

from __future__ import annotations

import itertools
import os
import re
import tempfile
import threading
from collections.abc import Callable, Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr
from scipy import integrate

from . import grids, netcdf, spectra
from .constants import KNOT
from .errors import CoverageError, DataFileError, InputError, OwmError, RouteError
from .nomenclature import NOMENCLATURE, set_attributes
from .route import GEOD

# one HDF5 lock per process, whichever process opened a file (on a cluster: the client)
netcdf.share_locks()

__all__ = [
    "BATHYMETRY_SCHEMA",
    "DEFAULT_MAX_GAP",
    "GROUPS",
    "READERS",
    "SCHEMA",
    "STANDARD_VARIABLES",
    "UnopenableNetCDFError",
    "check_period",
    "check_route_in_grid",
    "check_route_over_water",
    "coverage",
    "land_crossings",
    "open_bathymetry",
    "open_metocean",
    "probe_many",
    "probe_netcdf",
    "read_cmems",
    "read_era5",
    "read_nora3",
    "read_owm_panel",
    "sample",
    "still_water_depth",
    "write_bathymetry",
    "write_metocean",
]

#: Global attribute value marking the project's own metocean NetCDF schema.
SCHEMA = "metocean/1"
#: Global attribute value marking the project's own bathymetry NetCDF schema.
BATHYMETRY_SCHEMA = "bathymetry/1"
#: Variables of the standard metocean dataset, in their canonical order.
STANDARD_VARIABLES = (
    "hs_sea", "tp_sea", "dir_sea", "hs_swell", "tp_swell", "dir_swell",
    "wind_speed", "wind_dir", "water_level", "current_speed", "current_dir",
)  # fmt: skip
#: Variable groups: a source supplies a whole group or none of it.
GROUPS = {
    "waves": ("hs_sea", "tp_sea", "dir_sea", "hs_swell", "tp_swell", "dir_swell"),
    "wind": ("wind_speed", "wind_dir"),
    "water_level": ("water_level",),
    "currents": ("current_speed", "current_dir"),
}
#: Longest interval between two valid records that :func:`open_metocean` bridges linearly.
DEFAULT_MAX_GAP = pd.Timedelta("6h")

# The group variable whose all-NaN time stamps mark a missing record (tp/dir may be NaN where
# the partition is calm, so they cannot tell a hole from a calm).
_PRIMARY = {
    "waves": ("hs_sea", "hs_swell"),
    "wind": ("wind_speed",),
    "water_level": ("water_level",),
    "currents": ("current_speed",),
}
_DIRECTIONS = ("dir_sea", "dir_swell", "wind_dir")
_SPATIAL = ("latitude", "longitude")

# Accepted spellings of each canonical unit and their factor to it (compared lower-case, with
# runs of blanks collapsed).
_UNIT_ALIASES = {
    "m": {
        "m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
        "cm": 0.01, "centimeter": 0.01, "centimeters": 0.01, "centimetre": 0.01,
        "centimetres": 0.01, "mm": 0.001,
    },
    "s": {"s": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0, "seconds": 1.0},
    "degree": {
        "degree": 1.0, "degrees": 1.0, "deg": 1.0, "°": 1.0, "degree true": 1.0,
        "degrees true": 1.0, "degree_true": 1.0, "degrees_true": 1.0,
    },
    "m s-1": {
        "m s-1": 1.0, "m/s": 1.0, "m s**-1": 1.0, "m.s-1": 1.0, "m s^-1": 1.0, "ms-1": 1.0,
        "meter second-1": 1.0, "meters second-1": 1.0, "metre second-1": 1.0,
        "meter/second": 1.0, "cm s-1": 0.01, "cm/s": 0.01, "knot": KNOT, "knots": KNOT,
        "kn": KNOT, "kt": KNOT,
    },
}  # fmt: skip


# --------------------------------------------------------------------------------------------
# small helpers


def _name(path) -> str:
    return Path(path).name


def _fail(path, message: str, *, kind: str = "metocean") -> DataFileError:
    return DataFileError(f"{kind} file '{_name(path)}': {message}")


def _timestamp(value) -> str:
    return str(np.datetime_as_string(np.datetime64(value, "s"), unit="m"))


def _canonical_unit(name: str) -> str:
    return NOMENCLATURE[name].units


def _convert_units(da: xr.DataArray, unit: str, *, path, variable: str,
                   notes: list, kind: str = "metocean") -> xr.DataArray:  # fmt: skip
    """Return ``da`` in ``unit`` (m, s, degree or m s-1) from its ``units`` attribute.

    A missing ``units`` attribute is read as the source's documented unit (recorded in
    ``notes``); a unit that is not a spelling of ``unit`` is an error naming the variable.
    """
    found = da.attrs.get("units")
    if found is None or str(found).strip() in ("", "-"):
        notes.append(f"{variable}: no units attribute, read as {unit}")
        factor = 1.0
    else:
        key = " ".join(str(found).strip().lower().split())
        factor = _UNIT_ALIASES[unit].get(key)
        if factor is None:
            raise _fail(
                path,
                f"variable '{variable}' has units '{found}'; expected {unit} "
                f"(one of: {', '.join(_UNIT_ALIASES[unit])})", kind=kind,
            )
    out = da.astype(np.float64) * factor if factor != 1.0 else da.astype(np.float64)
    out.attrs = {}
    return out


def _bearing(east, north):
    """Bearing of the vector (east, north), clockwise from North in [0, 360). [°]"""
    if isinstance(east, xr.DataArray):
        return np.degrees(np.arctan2(east, north)) % 360.0
    out = np.arctan2(east, north, dtype=np.float64)  # float64 also from float32 components
    np.degrees(out, out=out)
    np.add(out, 360.0, out=out, where=out < 0.0)  # in place: cheaper than % on millions
    return out


#: atan(t) ≈ t·P(t²) on [0, 1], P of degree 7 (a least-squares minimax fit): 4e-8 rad, under
#: the float32 round-off of its evaluation (1.1e-7 rad = 6e-6°). Highest power first.
_ATAN_P = np.array([-0.0040562988977694975, 0.021869025740348477, -0.0559207727376487,
                    0.09642790958403187, -0.13908850641140197, 0.19946607351573478,
                    -0.3332986419075607, 0.9999993363638507], dtype=np.float32)  # fmt: skip
_ATAN_BLOCK = 1 << 14


def _bearing32(east, north) -> np.ndarray:
    """:func:`_bearing` of float32 components, as float64 degrees within 1e-5° of it.

    Sampled directions come from float32 unit vectors (accurate to ~1e-7), so numpy's
    full-precision atan2 (scalar, ~30 ns a value) buys nothing: the octant reduction
    t = min(|e|, |n|)/max(|e|, |n|) ∈ [0, 1], :data:`_ATAN_P` and the octant's reflection run as
    vectorised float32 passes over cache-sized blocks (~4× faster). NaN stays NaN."""
    shape = np.shape(east)
    east = np.ascontiguousarray(east, dtype=np.float32).reshape(-1)
    north = np.ascontiguousarray(north, dtype=np.float32).reshape(-1)
    out = np.empty(east.size)
    tiny = np.float32(np.finfo(np.float32).tiny)
    for start in range(0, east.size, _ATAN_BLOCK):
        sl = slice(start, start + _ATAN_BLOCK)
        e, n = east[sl], north[sl]
        ae, an = np.abs(e), np.abs(n)
        t = np.minimum(ae, an)
        big = np.maximum(ae, an)
        np.maximum(big, tiny, out=big)  # (0, 0): t = 0, bearing 0
        t /= big
        u = t * t
        poly = np.full_like(t, _ATAN_P[0])
        for c in _ATAN_P[1:]:
            poly *= u
            poly += c
        poly *= t
        deg = out[sl]
        np.multiply(poly, 180.0 / np.pi, out=deg)  # the first octant, in float64
        # reflections without masks: x − copysign(x − d, s) is d where s ≥ 0, 2x − d where s < 0
        np.subtract(an, ae, out=an)  # < 0 where |e| > |n|: 90° − d
        for x, s in ((45.0, an), (90.0, n), (180.0, e + np.float32(0.0))):  # e + 0: −0 → +0
            np.subtract(x, deg, out=deg)
            np.copysign(deg, s, out=deg)
            np.subtract(x, deg, out=deg)
    return out.reshape(shape)


def _coming_from(u, v):
    """Coming-from direction of a wind vector (u east, v north). [°]"""
    return _bearing(-u, -v)


def _going_to(u, v):
    """Going-to direction of a current vector (u east, v north). [°]"""
    return _bearing(u, v)


@lru_cache(maxsize=16)
def _tm10_ratio(gamma: float) -> float:
    """Tm−1,0 / Tp of the JONSWAP shape (0.90330 at γ = 3.3, 0.85722 at γ = 1). [-]

    Tm−1,0 = m₋₁/m₀ in Hz = 2π·m₋₁/m₀ in rad/s; evaluated on the normalised spectrum of
    :func:`owm_panel.spectra.jonswap` with Tp = 1 s, split at the peak ωp = 2π.
    """
    peak = 2.0 * np.pi

    def density(w):
        return float(spectra.jonswap(np.float64(w), 1.0, 1.0, gamma))

    def moment(f):
        lo = integrate.quad(f, 0.0, peak, limit=200, epsabs=0, epsrel=1e-11)[0]
        hi = integrate.quad(f, peak, np.inf, limit=200, epsabs=0, epsrel=1e-11)[0]
        return lo + hi

    return 2.0 * np.pi * moment(lambda w: density(w) / w) / moment(density)


def _tp_from_mean_period(period: xr.DataArray, kind: str, *, gamma: float = 3.3) -> xr.DataArray:
    """Peak period from a mean period of a JONSWAP sea (physics reference §2). [s]

    ``kind`` is ``"tm01"`` (m0/m1), ``"tm02"`` (√(m0/m2)) or ``"tm10"`` (m−1/m0, the energy
    period). The ratios are those of :func:`owm_panel.spectra.period_ratios` and
    :func:`_tm10_ratio`: 0.83433, 0.77740 and 0.90330 at γ = 3.3.
    """
    tm01, tm02 = spectra.period_ratios(gamma)
    ratio = {"tm01": tm01, "tm02": tm02, "tm10": _tm10_ratio(float(gamma))}[kind]
    return period / ratio


def _as_timedelta(value, what: str) -> pd.Timedelta:
    try:
        out = pd.Timedelta(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} = {value!r}; expected a duration such as '1h'") from None
    if pd.isna(out) or out <= pd.Timedelta(0):
        raise InputError(f"{what} = {value!r}; expected a positive duration")
    return out


# --------------------------------------------------------------------------------------------
# coordinates and time axis


# Run in a child process: opens each NetCDF file given and reads every group's and variable's
# metadata, printing "<index> ok" after each. netCDF-C 4.10 / HDF5 2.2 free a handle twice when
# they close a file after failing to read a corrupt attribute, and a failed open of a corrupt
# HDF5 file leaves their heap corrupt (the interpreter dies later, in a garbage collection):
# the child meets both instead, and stops after either (the files after it are probed in a new
# child). A file it could not open is never opened in the parent.
_PROBE = """
import os, sys
import netCDF4
print("ready", flush=True)
def walk(group):
    for name in group.ncattrs():
        group.getncattr(name)
    for var in group.variables.values():
        var.dimensions, var.dtype, var.shape
        for name in var.ncattrs():
            var.getncattr(name)
    for sub in group.groups.values():
        walk(sub)
def first(exc):
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__
for k, path in enumerate(sys.argv[1:]):
    try:
        ds = netCDF4.Dataset(path)
    except Exception as exc:
        print(k, "open", first(exc), flush=True)
        os._exit(3)  # the libraries' heap may be corrupt after a failed open
    try:
        walk(ds)
    except Exception as exc:
        print(k, "bad", first(exc), flush=True)
        os._exit(3)  # never close a handle after such an error: that is what crashes
    ds.close()
    print(k, "ok", flush=True)
"""
#: Seconds a child may spend on one file's header before the file is declared unreadable (a
#: header reads in milliseconds; a corrupt one can loop in netCDF-C forever).
_PROBE_TIMEOUT = 10.0
#: Seconds a child may take to start (import netCDF4) on a loaded machine.
_PROBE_START_TIMEOUT = 120.0
#: Probe results per file state (resolved path, size, mtime): None (intact) or (what, reason)
#: with ``what`` "open" (the library cannot open it) or "bad" (a corrupt header or attribute).
_PROBED: dict[tuple, tuple[str, str] | None] = {}


class UnopenableNetCDFError(DataFileError):
    """The NetCDF library could not open a NetCDF-4 (HDF5) file in the probe's child process;
    ``reason`` is its message. Readers re-raise it in their own words, without opening it."""

    def __init__(self, message: str, *, reason: str):
        super().__init__(message)
        self.reason = reason


def _probe_child(paths: list[str], report) -> int:
    """Probe ``paths`` in one child process, until the first file that fails, calling
    ``report(index, result)`` for each file as the child reaches it; files after a failure
    are not reported. Returns how many were."""
    import queue
    import subprocess
    import sys
    import threading

    proc = subprocess.Popen([sys.executable, "-c", _PROBE, *paths], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    lines: queue.Queue = queue.Queue()

    def pump():
        for line in proc.stdout:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    count = 0

    def put(result):
        nonlocal count
        report(count, result)
        count += 1

    started = False
    try:
        while True:
            try:
                line = lines.get(timeout=_PROBE_TIMEOUT if started else _PROBE_START_TIMEOUT)
            except queue.Empty:
                proc.kill()
                if started:
                    put(("bad", "the NetCDF library did not finish reading its header in "
                                f"{_PROBE_TIMEOUT:.0f} s"))
                return count
            if line is None:
                break
            if line == "ready\n":
                started = True
                continue
            _, status, *why = line.rstrip("\n").split(" ", 2)
            why = why[0] if why else ""
            put(None if status == "ok" else ("open", why) if status == "open"
                else ("bad", f"a corrupt header or attribute: {why}"))
        code = proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        proc.stdout.close()
    if started and code != 3 and count < len(paths):  # 3: the child named the bad file
        put(("bad", f"the NetCDF library crashed reading it (exit {code})"))
    return count


#: Guards :data:`_PROBED` and :data:`_PENDING`; notified as results arrive.
_PROBE_LOCK = threading.Condition()
#: File states a probe in a background thread is about to report (:func:`probe_many`).
_PENDING: set[tuple] = set()


def _run_probes(todo: list[tuple]) -> None:
    """Probe the file states ``todo`` (all in :data:`_PENDING`), one child process for all
    (one more after each file that kills it), publishing each result as it arrives."""
    try:
        while todo:
            def report(index, result, batch=todo):
                with _PROBE_LOCK:
                    _PROBED[batch[index]] = result
                    _PENDING.discard(batch[index])
                    _PROBE_LOCK.notify_all()

            done = _probe_child([k[0] for k in todo], report)
            if done == 0:
                report(0, ("bad", "the NetCDF probe did not start"))
                done = 1
            todo = todo[done:]
    finally:  # whatever went unreported is probed again by whoever needs it
        with _PROBE_LOCK:
            _PENDING.difference_update(todo)
            _PROBE_LOCK.notify_all()


def _probe_all(keys: Sequence[tuple], *, wait: bool = True) -> dict | None:
    """Probe the file states of ``keys`` not probed or being probed yet, in one child
    process, and remember the results; with ``wait``, until every one of ``keys`` has its
    result (returned, by key), else in a background thread (:func:`probe_netcdf` then waits
    for its file's)."""
    keys = list(dict.fromkeys(keys))
    while True:
        with _PROBE_LOCK:
            if len(_PROBED) > 4096:
                _PROBED.clear()  # bounded: file states of a long session
            todo = [k for k in keys if k not in _PROBED and k not in _PENDING]
            _PENDING.update(todo)
        if todo and not wait:
            threading.Thread(target=_run_probes, args=(todo,), daemon=True,
                             name="owm-panel-probe").start()
            return
        if todo:
            _run_probes(todo)
        if not wait:
            return None
        with _PROBE_LOCK:
            _PROBE_LOCK.wait_for(lambda: _PENDING.isdisjoint(keys))
            if all(k in _PROBED for k in keys):
                return {k: _PROBED[k] for k in keys}
        # a result lost (its probe failed unexpectedly, or a long session's bound cleared
        # it): never "intact" by default, probed again


def _probe_key(path: Path) -> tuple | None:
    """The file state a probe result holds for, or None if the file needs no probe (missing,
    unreadable or without an HDF5 signature: the readers name those)."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
        st = path.stat()
    except OSError:
        return None
    if head != b"\x89HDF\r\n\x1a\n":
        return None  # classic NetCDF has no HDF5 heap: the crash needs an HDF5 (NetCDF-4) file
    return (str(path.resolve()), st.st_size, st.st_mtime_ns)


def probe_many(paths) -> None:
    """Start probing every NetCDF-4 file of ``paths`` not probed yet, in one child process
    in the background, for :func:`probe_netcdf` (which waits for its file's result and
    raises, file by file, where it is called): the files are opened as the child reaches
    them, not once it has read every header (0.9 s for 119 files).

    Parameters
    ----------
    paths : iterable of str or path-like
        Files of any kind: those without an HDF5 (NetCDF-4) signature, or missing, are
        skipped (the readers name them).
    """
    _probe_all([k for k in (_probe_key(Path(p)) for p in paths) if k is not None], wait=False)


def probe_netcdf(path, *, kind: str = "metocean") -> None:
    """Raise :class:`DataFileError` if reading the metadata of a NetCDF file would fail in a
    way that crashes the interpreter (a corrupt HDF5 attribute); checked once per file state
    in a child process (about 0.3 s, most of it starting the child).

    Parameters
    ----------
    path : str, path-like or sequence of them
        File(s); files without an HDF5 (NetCDF-4) signature are left to the readers. Several
        files are probed in one child process, and the first bad one (in the given order) is
        named.
    kind : str, default "metocean"
        Word naming the file in the message (``"bathymetry"``, ``"RAO"``, ``"results"``).
    """
    many = [path] if isinstance(path, str | os.PathLike) else list(path)
    keys = [(Path(p), _probe_key(Path(p))) for p in many]
    results = _probe_all([k for _, k in keys if k is not None])
    for p, key in keys:
        found = None if key is None else results[key]
        if found is None:
            continue
        what, why = found
        message = f"{kind} file '{p.name}': cannot be read as NetCDF ({why}); expected " + (
            "an intact NetCDF file" if what == "bad" else "a NetCDF file")
        if what == "open":
            raise UnopenableNetCDFError(message, reason=why)
        raise DataFileError(message)


def _chunk_as_stored(ds: xr.Dataset, chunks: dict, path: Path) -> xr.Dataset:
    """``ds`` (opened lazily, no dask) in dask blocks of about ``chunks["time"]`` records: the
    nearest whole number (≥ 1) of the file's own chunks along time. A block that cut a stored
    chunk would read and decompress it twice (and xarray warns of it, once per file)."""
    from dask.base import tokenize

    want = int(chunks["time"])
    stored = [v.encoding.get("preferred_chunks", {}).get("time") for v in ds.variables.values()
              if "time" in v.dims]
    stored = max((int(n) for n in stored if n), default=0)
    aligned = dict(chunks, time=max(round(want / stored), 1) * stored if stored else want)
    # named after the file and its version, as xarray.open_dataset names its blocks
    return ds.chunk(aligned, token=tokenize(str(path), path.stat().st_mtime_ns, aligned))


def _open_netcdf(path, *, chunks=None, kind="metocean") -> xr.Dataset:
    path = Path(path)
    if not path.is_file():
        raise DataFileError(f"{kind} file '{path}': no such file")
    try:
        probe_netcdf(path, kind=kind)
        if not chunks or "time" not in chunks:
            return xr.open_dataset(path, chunks=chunks)
        return _chunk_as_stored(xr.open_dataset(path), chunks, path)
    except UnopenableNetCDFError as exc:
        raise _fail(path, f"cannot be read as NetCDF ({exc.reason}); expected a NetCDF file",
                    kind=kind) from None
    except DataFileError:
        raise
    except Exception as exc:  # netCDF4/HDF5 raise many types for a corrupt file
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise _fail(path, f"cannot be read as NetCDF ({first}); expected a NetCDF file",
                    kind=kind) from None


def _standardise_coords(ds: xr.Dataset, path) -> xr.Dataset:
    """Rename, sort and check coordinates: ``time`` ascending and unique, ``latitude`` and
    ``longitude`` ascending with longitude in [−180, 180), ensembles on ``member``."""
    renames = {}
    for old, new in (("valid_time", "time"), ("lat", "latitude"), ("lon", "longitude"),
                     ("number", "member"), ("realization", "member")):  # fmt: skip
        if old in ds.variables and new not in ds.variables:
            renames[old] = new
    ds = ds.rename(renames)
    if "member" in ds.variables and "member" not in ds.dims:
        ds = ds.drop_vars("member")  # ERA5's scalar 'number' of a deterministic run
    if "expver" in ds.dims:
        raise _fail(path, "has an 'expver' dimension; expected one experiment version")
    ds = ds.drop_vars([v for v in ("expver",) if v in ds.variables])
    if "time" not in ds.dims:
        raise _fail(path, f"has no 'time' dimension (dims {tuple(ds.dims)}); expected time")
    if not np.issubdtype(ds["time"].dtype, np.datetime64):
        raise _fail(path, f"'time' has dtype {ds['time'].dtype} (not decoded); expected CF "
                          "times with a 'units' attribute such as 'hours since 1950-01-01'")
    _check_times(ds["time"].values, path)
    for dim in _SPATIAL:
        if dim in ds.variables and dim not in ds.dims:
            continue  # a scalar position of a point series, handled by the reader
        if dim not in ds.dims:
            continue
        values = np.asarray(ds[dim].values, dtype=np.float64)
        if dim == "longitude" and (values.max() >= 180.0 or values.min() < -180.0):
            ds = ds.assign_coords(longitude=((values + 180.0) % 360.0) - 180.0)
        if ds.sizes[dim] > 1 and not np.all(np.diff(ds[dim].values) > 0):
            ds = ds.sortby(dim)
        values = np.asarray(ds[dim].values, dtype=np.float64)
        if values.size > 1 and not np.all(np.diff(values) > 0):
            k = int(np.flatnonzero(np.diff(values) <= 0)[0])
            raise _fail(path, f"'{dim}' has a duplicated value {values[k]}; expected unique "
                              "coordinates")
        ds = ds.assign_coords({dim: values})
    return ds


def _check_times(times: np.ndarray, path, *, variable: str = "time") -> None:
    """Raise naming the first duplicated or unsorted time stamp."""
    if times.size and np.isnat(times).any():
        k = int(np.flatnonzero(np.isnat(times))[0])
        raise _fail(path, f"'{variable}' value {k} is missing (NaT); expected valid times")
    step = np.diff(times.astype("datetime64[ns]").astype(np.int64))
    bad = np.flatnonzero(step <= 0)
    if bad.size:
        k = int(bad[0]) + 1
        kind = "duplicated" if step[bad[0]] == 0 else "unsorted"
        raise _fail(
            path,
            f"'{variable}' is {kind} at index {k} ({_timestamp(times[k])} after "
            f"{_timestamp(times[k - 1])}); expected strictly increasing times",
        )


# --------------------------------------------------------------------------------------------
# assembling the wave partitions (shared by every reader)


_PERIOD_KINDS = (("tp", None), ("tm01", "tm01"), ("tm10", "tm10"), ("tm02", "tm02"))


def _period_chain(raw: dict, names: Mapping[str, str], notes: list, suffix: str = ""):
    """Peak period from the first available of Tp, Tm01, Tm−1,0, Tm02 (mean periods converted
    with the JONSWAP γ = 3.3 ratio); where it is NaN the next available one fills in.

    Returns the period and the source name it mainly comes from, or (None, None)."""
    result, first = None, None
    for key, kind in _PERIOD_KINDS:
        key = key + suffix
        if key not in raw:
            continue
        period = raw[key] if kind is None else _tp_from_mean_period(raw[key], kind)
        label = f"tp{suffix or ' (total sea)'}"
        if result is None:
            result, first = period, names[key]
            if kind is not None:
                notes.append(f"{label} from {names[key]} ({kind}) with the JONSWAP γ = 3.3 ratio")
        else:
            result = result.fillna(period)
            notes.append(f"{label}: where {first} is NaN, from {names[key]}"
                         + ("" if kind is None else f" ({kind}, JONSWAP γ = 3.3 ratio)"))
    return result, first


def _assemble_waves(raw: dict, names: Mapping[str, str], path, notes: list) -> dict:
    """Standard wave variables from a reader's intermediate ones (empty if the file has none).

    Intermediate names: ``hs, tp, tm01, tm02, tm10, dir`` (total sea) and the same with
    ``_sea``, ``_swell`` and ``_swell2`` suffixes; directions are already coming-from.

    Rules (recorded in ``notes``, which end up in the dataset's ``conversions`` attribute):

    - partitions present: sea and swell as given; a secondary swell is merged into the swell by
      energy, Hs = √(Hs₁² + Hs₂²), keeping the primary swell's period and direction; a missing
      partition has Hs = 0;
    - a partition without its own period or direction takes the total sea's (peak period, or a
      mean period converted with the JONSWAP γ = 3.3 ratio) and mean direction;
    - total sea only: it is the sea partition and the swell is zero (Hs 0, Tp and dir NaN).
    """
    partitioned = "hs_sea" in raw or "hs_swell" in raw
    if not partitioned and "hs" not in raw:
        return {}

    def need(value, expected):
        if value is None:
            raise _fail(path, f"has wave heights but no {expected}; expected one of them")
        return value

    tp_total, tp_name = _period_chain(raw, names, notes)
    dir_total = raw.get("dir")
    period_names = ", ".join(n for k, n in names.items() if k in ("tp", "tm01", "tm10", "tm02"))
    out = {}
    if not partitioned:
        notes.append(f"total sea only ({names['hs']}): put in the sea partition, swell Hs = 0")
        out["hs_sea"] = raw["hs"]
        out["tp_sea"] = need(tp_total, f"wave period ({period_names})")
        out["dir_sea"] = need(dir_total, f"wave direction ({names.get('dir', 'dir')})")
        zero = xr.zeros_like(raw["hs"]).where(raw["hs"].notnull())
        out["hs_swell"] = zero
        out["tp_swell"] = xr.full_like(zero, np.nan)
        out["dir_swell"] = xr.full_like(zero, np.nan)
        return out
    template = raw.get("hs_sea", raw.get("hs_swell"))
    for part in ("sea", "swell"):
        hs = raw.get(f"hs_{part}")
        if hs is None:
            notes.append(f"no {part} partition in the file: hs_{part} = 0")
            hs = xr.zeros_like(template).where(template.notnull())
        if part == "swell" and "hs_swell2" in raw:
            notes.append(
                f"secondary swell {names['hs_swell2']} merged into the swell by energy, "
                f"Hs = sqrt({names.get('hs_swell', 'hs_swell')}² + {names['hs_swell2']}²)"
            )
            hs = np.sqrt(hs**2 + raw["hs_swell2"].fillna(0.0) ** 2)
        tp, _ = _period_chain(raw, names, notes, f"_{part}")
        if tp is None:
            tp = need(tp_total, f"wave period ({period_names})")
            notes.append(f"tp_{part}: no partition period in the file, total-sea {tp_name} used")
        direction = raw.get(f"dir_{part}")
        if direction is None:
            direction = need(dir_total, f"wave direction ({names.get('dir', 'dir')})")
            notes.append(
                f"dir_{part}: no partition direction in the file, total-sea {names['dir']} used"
            )
        out[f"hs_{part}"], out[f"tp_{part}"], out[f"dir_{part}"] = hs, tp, direction
    return out


def _finish_reader(out: dict, ds: xr.Dataset, path, fmt: str, notes: list,
                   attrs: Mapping | None = None) -> xr.Dataset:  # fmt: skip
    """Build the reader's dataset (whole groups only), with provenance attributes."""
    if not out:
        raise _fail(path, f"has none of the {fmt} variables this reader knows; expected some of "
                          f"{', '.join(READER_MAPS[fmt])}")
    result = xr.Dataset({k: v for k, v in out.items()}, coords={"time": ds["time"]})
    for dim in (*_SPATIAL, "member"):
        if dim in ds.dims:
            result = result.assign_coords({dim: ds[dim]})
    result = result.reset_coords(drop=True)
    allowed = {"member", "time", *_SPATIAL}
    for var in result.data_vars:
        if not set(result[var].dims) <= allowed:
            raise _fail(path, f"variable '{var}' has dims {result[var].dims}; expected time and "
                              "latitude/longitude (a rectilinear grid) or time only")
    keep = [d for d in ("member", "time", *_SPATIAL) if d in result.dims]
    result = result.transpose(*keep)
    result.attrs = {
        "source_format": fmt,
        "source_file": str(Path(path).resolve()),
        "conversions": "; ".join(dict.fromkeys(notes)),
        **(attrs or {}),
    }
    return set_attributes(result)


def _collect(ds: xr.Dataset, variable_map: Mapping[str, str], path, notes: list,
             units: Mapping[str, str]) -> tuple[dict, dict]:  # fmt: skip
    """Intermediate variables in canonical units, and intermediate → source names."""
    raw, names = {}, {}
    for source, name in variable_map.items():
        if source in ds.data_vars:
            raw[name] = _convert_units(ds[source], units[name], path=path, variable=source,
                                       notes=notes)  # fmt: skip
            names[name] = source
    return raw, names


def _unit_of(name: str) -> str:
    """Canonical unit of an intermediate name (hs*, tp*/tm*, dir*, u/v/speed, level)."""
    if name.startswith(("hs", "water_level")):
        return "m"
    if name.startswith(("tp", "tm")):
        return "s"
    if name.startswith(("dir", "wind_dir")):
        return "degree"
    return "m s-1"


def _units_for(variable_map: Mapping[str, str]) -> dict:
    return {name: _unit_of(name) for name in variable_map.values()}


def _wind_and_currents(raw: dict, names: Mapping[str, str], path) -> dict:
    out = {}
    if "u_wind" in raw or "v_wind" in raw:
        if not ("u_wind" in raw and "v_wind" in raw):
            have, miss = ("u10", "v10") if "u_wind" in raw else ("v10", "u10")
            raise _fail(path, f"has wind component '{have}' but not '{miss}'; expected both")
        out["wind_speed"] = np.hypot(raw["u_wind"], raw["v_wind"])
        out["wind_dir"] = _coming_from(raw["u_wind"], raw["v_wind"])
    elif "wind_speed" in raw or "wind_dir" in raw:
        for key in ("wind_speed", "wind_dir"):
            if key not in raw:
                other = names.get("wind_speed", names.get("wind_dir"))
                raise _fail(path, f"has '{other}' but no wind {key.split('_')[1]}; expected both "
                                  "wind speed and direction")
            out[key] = raw[key]
    if "water_level" in raw:
        out["water_level"] = raw["water_level"]
    if "u_current" in raw or "v_current" in raw:
        if not ("u_current" in raw and "v_current" in raw):
            have = names.get("u_current", names.get("v_current"))
            raise _fail(path, f"has current component '{have}' but not the other; expected "
                              "both uo and vo")
        out["current_speed"] = np.hypot(raw["u_current"], raw["v_current"])
        out["current_dir"] = _going_to(raw["u_current"], raw["v_current"])
    return out


# --------------------------------------------------------------------------------------------
# readers

#: CMEMS (Copernicus Marine) wave and physics names → intermediate names. VTM01_* are mean
#: periods Tm01, VTM10 the energy period Tm−1,0, VTM02 the zero-crossing period; VMDR* are
#: coming-from; uo/vo are eastward/northward velocity; zos the sea surface height.
VARIABLE_MAP_CMEMS = {
    "VHM0_WW": "hs_sea", "VTM01_WW": "tm01_sea", "VMDR_WW": "dir_sea",
    "VHM0_SW1": "hs_swell", "VTM01_SW1": "tm01_swell", "VMDR_SW1": "dir_swell",
    "VHM0_SW2": "hs_swell2",
    "VHM0": "hs", "VTPK": "tp", "VMDR": "dir", "VTM10": "tm10", "VTM02": "tm02",
    "zos": "water_level", "uo": "u_current", "vo": "v_current",
}  # fmt: skip

#: ERA5 (ECMWF) short names → intermediate names. mwp, mpww and mpts are Tm−1,0 (reciprocal
#: frequency moment, ECMWF parameter database), mp1 is Tm01, mp2 Tm02, pp1d the peak period;
#: mwd/mdww/mdts are coming-from; u10/v10 the 10 m wind; wind/dwi the wave model's 10 m wind.
VARIABLE_MAP_ERA5 = {
    "shww": "hs_sea", "pp1dw": "tp_sea", "mpww": "tm10_sea", "mdww": "dir_sea",
    "shts": "hs_swell", "pp1ds": "tp_swell", "mpts": "tm10_swell", "mdts": "dir_swell",
    "swh": "hs", "pp1d": "tp", "mp1": "tm01", "mwp": "tm10", "mp2": "tm02", "mwd": "dir",
    "u10": "u_wind", "v10": "v_wind", "wind": "wind_speed", "dwi": "wind_dir",
}  # fmt: skip

#: NORA3 (``metocean-api``) names → intermediate names. ``thq*`` are going-to directions,
#: converted to coming-from on read; tp* are peak periods, tm1/tm2 the mean periods Tm01/Tm02.
VARIABLE_MAP_NORA3 = {
    "hs_sea": "hs_sea", "tp_sea": "tp_sea", "thq_sea": "dirto_sea",
    "hs_swell": "hs_swell", "tp_swell": "tp_swell", "thq_swell": "dirto_swell",
    "hs": "hs", "tp": "tp", "tm1": "tm01", "tm2": "tm02", "thq": "dirto",
    "wind_speed_10m": "wind_speed", "wind_direction_10m": "wind_dir",
}  # fmt: skip


def read_cmems(path, *, chunks=None) -> xr.Dataset:
    """Read a Copernicus Marine wave and/or physics NetCDF file into standard variables.

    Parameters
    ----------
    path : str or path-like
        NetCDF file with CMEMS names (:data:`VARIABLE_MAP_CMEMS`).
    chunks : dict, optional
        Passed to :func:`xarray.open_dataset` for lazy (dask) reading.

    Returns
    -------
    xarray.Dataset
        The standard variables of the groups the file provides (waves, water level, currents),
        on ``time`` and (``latitude``, ``longitude``) ascending; provenance and every fallback
        used in the attribute ``conversions``.

    Notes
    -----
    Partitions without their own period or direction (the MFWAM reanalysis gives VHM0_WW and
    VHM0_SW1 but no VTM01_* or VMDR_*) take the total sea's VTPK and VMDR; the secondary swell
    VHM0_SW2 is merged into the swell by energy (see :func:`_assemble_waves`). Physics
    velocities at several depths are taken at the shallowest one. Land cells stay NaN.
    """
    return _from_cmems(_open_netcdf(path, chunks=chunks), path)


def _from_cmems(ds: xr.Dataset, path) -> xr.Dataset:
    """:func:`read_cmems` of the file's opened dataset."""
    ds = _standardise_coords(ds, path)
    if "depth" in ds.dims:
        ds = ds.isel(depth=int(np.argmin(np.abs(ds["depth"].values))), drop=True)
    notes: list[str] = []
    raw, names = _collect(ds, VARIABLE_MAP_CMEMS, path, notes, _units_for(VARIABLE_MAP_CMEMS))
    out = _assemble_waves(raw, names, path, notes)
    out.update(_wind_and_currents(raw, names, path))
    return _finish_reader(out, ds, path, "cmems", notes)


def read_era5(path, *, chunks=None) -> xr.Dataset:
    """Read an ERA5 (ECMWF) single-level wave/wind NetCDF file into standard variables.

    Parameters
    ----------
    path : str or path-like
        NetCDF file with ECMWF short names (:data:`VARIABLE_MAP_ERA5`), as the Climate Data
        Store delivers it (``time`` or ``valid_time``, longitude 0–360 or −180–180, latitude
        descending).
    chunks : dict, optional
        Passed to :func:`xarray.open_dataset`.

    Returns
    -------
    xarray.Dataset
        Waves and wind in standard variables, longitude in [−180, 180), latitude ascending.

    Notes
    -----
    ECMWF's partition periods ``mpww`` and ``mpts`` and the total ``mwp`` are mean periods from
    the reciprocal frequency moment, Tm−1,0 = m₋₁/m₀ (not Tm01), see [2]_. They become peak
    periods with the JONSWAP γ = 3.3 ratio Tm−1,0/Tp = 0.90330; ``mp1`` (Tm01) and ``mp2``
    (Tm02) use 0.83433 and 0.77740. The peak periods ``pp1d``, ``pp1dw``, ``pp1ds`` are used as
    they are when present. Wind comes from ``u10``/``v10`` (speed √(u² + v²), coming-from
    direction atan2(−u, −v)) or the wave model's ``wind``/``dwi``.
    """
    return _from_era5(_open_netcdf(path, chunks=chunks), path)


def _from_era5(ds: xr.Dataset, path) -> xr.Dataset:
    """:func:`read_era5` of the file's opened dataset."""
    ds = _standardise_coords(ds, path)
    notes: list[str] = []
    raw, names = _collect(ds, VARIABLE_MAP_ERA5, path, notes, _units_for(VARIABLE_MAP_ERA5))
    out = _assemble_waves(raw, names, path, notes)
    out.update(_wind_and_currents(raw, names, path))
    return _finish_reader(out, ds, path, "era5", notes)


_NORA3_POSITION = re.compile(r"LONGITUDE:\s*([-+0-9.eE]+)[,;\s]+LATITUDE:\s*([-+0-9.eE]+)")


def _read_nora3_csv(path) -> tuple[xr.Dataset, dict, dict]:
    """The NORA3 CSV's table as a point dataset, its units and the position of its parts."""
    header, units, positions = [], {}, {}
    try:
        with open(path, encoding="utf8") as f:
            for line in f:
                if not line.startswith("#"):
                    break
                header.append(line)
    except (OSError, UnicodeDecodeError) as exc:
        raise _fail(path, f"cannot be read as text ({exc}); expected a CSV file") from None
    for line in header:
        match = _NORA3_POSITION.search(line)
        if match:
            product = line[1:].split(";")[0].split()[0]
            positions[product] = (float(match.group(1)), float(match.group(2)))
        fields = line[1:].rstrip("\n").split(";")
        if len(fields) == 4 and fields[0] != "Variable_name":
            units[fields[0]] = fields[3]
    try:
        table = pd.read_csv(path, skiprows=len(header), index_col=0)
    except (ValueError, pd.errors.ParserError) as exc:
        raise _fail(path, f"cannot be parsed as CSV ({exc}); expected a metocean-api CSV") from None
    if table.index.name != "time":
        raise _fail(path, f"first column is '{table.index.name}'; expected 'time'")
    try:
        times = pd.to_datetime(table.index, utc=True).tz_localize(None)
    except (ValueError, TypeError) as exc:
        raise _fail(path, f"column 'time' has a value that is not a time ({exc})") from None
    bad = [c for c in table.columns if not pd.api.types.is_numeric_dtype(table[c])]
    if bad:
        column = bad[0]
        numbers = pd.to_numeric(table[column], errors="coerce")
        k = int(np.flatnonzero(numbers.isna() & table[column].notna())[0])
        raise _fail(path, f"column '{column}' line {len(header) + 2 + k} has "
                          f"'{table[column].iloc[k]}'; expected a number")  # fmt: skip
    ds = xr.Dataset(
        {c: ("time", table[c].to_numpy(dtype=np.float64)) for c in table.columns},
        coords={"time": times.to_numpy(dtype="datetime64[ns]")},
    )
    for column, unit in units.items():
        if column in ds:
            ds[column].attrs["units"] = unit
    return ds, units, positions


def read_nora3(path, *, chunks=None) -> xr.Dataset:
    """Read a NORA3 point series (CSV or NetCDF, as ``metocean-api`` writes them).

    Parameters
    ----------
    path : str or path-like
        ``.csv`` with a ``time`` column and :data:`VARIABLE_MAP_NORA3` columns after ``#``
        header lines, or the NetCDF that ``metocean-api`` saves (``wind_speed`` and
        ``wind_direction`` on a ``height`` dimension, of which 10 m is used).
    chunks : dict, optional
        Passed to :func:`xarray.open_dataset` for NetCDF files.

    Returns
    -------
    xarray.Dataset
        A point series (dims ``time`` only) of waves and wind; the wave point's position, when
        the file gives it, in the attributes ``point_longitude`` and ``point_latitude``.

    Notes
    -----
    NORA3 wave directions (``thq``, ``thq_sea``, ``thq_swell``) are *going-to*; they are
    turned into coming-from as θ_from = (θ_to + 180°) mod 360°. Wind directions are already
    coming-from. The old CSV header carries no units; NORA3's documented units (m, s, degree,
    m/s) are then assumed and recorded; the newer header's units are checked.
    """
    path = Path(path)
    if not path.is_file():
        raise DataFileError(f"metocean file '{path}': no such file")
    if path.suffix.lower() in (".csv", ".txt"):
        return _from_nora3(None, path)
    return _from_nora3(_open_netcdf(path, chunks=chunks), path)


def _from_nora3(ds: xr.Dataset | None, path) -> xr.Dataset:
    """:func:`read_nora3` of the NetCDF file's opened dataset (``None``: read the CSV)."""
    path = Path(path)
    notes: list[str] = []
    attrs = {}
    if ds is None:
        ds, units, positions = _read_nora3_csv(path)
        if not units:
            notes.append("CSV header has no units: NORA3 documented units (m, s, degree, m/s)")
            for var in ds.data_vars:
                if var in VARIABLE_MAP_NORA3:
                    ds[var].attrs["units"] = _unit_of(VARIABLE_MAP_NORA3[var])
        wave = next((v for k, v in positions.items() if "wave" in k.lower()), None)
        position = wave or next(iter(positions.values()), None)
    else:
        position = None
        if "longitude" in ds.variables and ds["longitude"].ndim == 0:
            position = (float(ds["longitude"]), float(ds["latitude"]))
        ds = ds.drop_vars([v for v in ("longitude", "latitude") if v in ds.variables])
        for name in ("wind_speed", "wind_direction"):
            if name in ds.data_vars and "height" in ds[name].dims:
                heights = np.asarray(ds["height"].values, dtype=float)
                if not np.any(np.isclose(heights, 10.0)):
                    raise _fail(path, f"'{name}' has heights {heights.tolist()} m; expected 10 m")
                level = ds[name].isel(height=int(np.argmin(np.abs(heights - 10.0))), drop=True)
                ds[f"{name}_10m"] = level
        ds = ds.drop_vars(
            [v for v in ("wind_speed", "wind_direction") if v in ds.data_vars], errors="ignore"
        )
        ds = ds.drop_dims([d for d in ("height",) if d in ds.dims])
    ds = _standardise_coords(ds, path)
    if any(dim in ds.dims for dim in _SPATIAL):
        raise _fail(path, f"has dims {tuple(ds.dims)}; expected a NORA3 point series on 'time'")
    if position is not None:
        lon = position[0] if -180.0 <= position[0] < 180.0 else (position[0] + 180) % 360 - 180
        attrs = {"point_longitude": lon, "point_latitude": position[1]}
    raw, names = _collect(ds, VARIABLE_MAP_NORA3, path, notes, _units_for(VARIABLE_MAP_NORA3))
    for key in [k for k in raw if k.startswith("dirto")]:
        raw[key.replace("dirto", "dir")] = (raw.pop(key) + 180.0) % 360.0
        names[key.replace("dirto", "dir")] = names.pop(key)
        notes.append(f"{names[key.replace('dirto', 'dir')]}: going-to turned into coming-from")
    out = _assemble_waves(raw, names, path, notes)
    out.update(_wind_and_currents(raw, names, path))
    return _finish_reader(out, ds, path, "nora3", notes, attrs)


def read_owm_panel(path, *, chunks=None) -> xr.Dataset:
    """Read a file of the project's own schema (``owm_panel_schema = "metocean/1"``).

    Parameters
    ----------
    path : str or path-like
        NetCDF written by :func:`write_metocean`.
    chunks : dict, optional
        Passed to :func:`xarray.open_dataset`.

    Returns
    -------
    xarray.Dataset
        The standard metocean dataset as stored, checked: every standard variable present with
        its canonical unit, coordinates as the conventions require.
    """
    return _from_owm_panel(_open_netcdf(path, chunks=chunks), path)


def _from_owm_panel(ds: xr.Dataset, path) -> xr.Dataset:
    """:func:`read_owm_panel` of the file's opened dataset."""
    found = ds.attrs.get("owm_panel_schema")
    if found != SCHEMA:
        raise _fail(path, f"global attribute owm_panel_schema is {found!r}; expected '{SCHEMA}'")
    ds = _standardise_coords(ds, path)
    missing = [v for v in STANDARD_VARIABLES if v not in ds.data_vars]
    if missing:
        raise _fail(path, f"has no variable '{missing[0]}'; expected all of "
                          f"{', '.join(STANDARD_VARIABLES)}")  # fmt: skip
    for var in STANDARD_VARIABLES:
        expected = _canonical_unit(var)
        found = ds[var].attrs.get("units")
        if found != expected:
            words = "has no units attribute" if found is None else f"has units '{found}'"
            raise _fail(path, f"variable '{var}' {words}; expected '{expected}'")
        allowed = {"time", "member", *_SPATIAL}
        if not set(ds[var].dims) <= allowed:
            raise _fail(path, f"variable '{var}' has dims {ds[var].dims}; expected a subset "
                              "of (member, time, latitude, longitude)")  # fmt: skip
    ds = ds[list(STANDARD_VARIABLES)]
    keep = [d for d in ("member", "time", *_SPATIAL) if d in ds.dims]
    ds = ds.transpose(*keep)
    # earlier provenance (sources, conversions) stays; this file is now the source
    ds.attrs["source_format"] = "owm_panel"
    ds.attrs["source_file"] = str(Path(path).resolve())
    return set_attributes(ds)


#: Format name → reader. Each reader takes ``(path, *, chunks=None)``.
READERS: dict[str, Callable[..., xr.Dataset]] = {
    "owm_panel": read_owm_panel,
    "cmems": read_cmems,
    "era5": read_era5,
    "nora3": read_nora3,
}
READER_MAPS = {
    "owm_panel": dict.fromkeys(STANDARD_VARIABLES),
    "cmems": VARIABLE_MAP_CMEMS,
    "era5": VARIABLE_MAP_ERA5,
    "nora3": VARIABLE_MAP_NORA3,
}


#: Format name → reader of a file's opened (raw) NetCDF dataset, ``(ds, path)``.
_FROM_DATASET: dict[str, Callable[[xr.Dataset, Path], xr.Dataset]] = {
    "owm_panel": _from_owm_panel,
    "cmems": _from_cmems,
    "era5": _from_era5,
    "nora3": _from_nora3,
}


def _format_of(ds: xr.Dataset, path) -> str:
    """Format of an opened NetCDF metocean file from its schema attribute and variable names."""
    if "owm_panel_schema" in ds.attrs:
        return "owm_panel"
    names = set(ds.variables)
    if "wind_speed" in names and "height" in ds.dims:
        return "nora3"
    for fmt in ("cmems", "era5", "nora3"):
        if names & set(READER_MAPS[fmt]):
            return fmt
    raise _fail(path, f"has none of the known variables (variables {sorted(names)[:8]}); "
                      f"expected CMEMS, ERA5, NORA3 or owm_panel names")  # fmt: skip


def _detect_format(path) -> str:
    """Format of a metocean file from its suffix, schema attribute and variable names."""
    path = Path(path)
    if path.suffix.lower() in (".csv", ".txt"):
        return "nora3"
    with _open_netcdf(path) as ds:
        return _format_of(ds, path)


def _read_metocean(path: Path, format: str, chunks) -> xr.Dataset:
    """One metocean file in standard variables; ``format="auto"`` detects the format from the
    dataset the reader then uses (each file is opened once)."""
    if format != "auto":
        return READERS[format](path, chunks=chunks)
    if path.suffix.lower() in (".csv", ".txt"):
        return read_nora3(path, chunks=chunks)
    ds = _open_netcdf(path, chunks=chunks)
    try:
        return _FROM_DATASET[_format_of(ds, path)](ds, path)
    except BaseException:
        ds.close()
        raise


# --------------------------------------------------------------------------------------------
# merging


def _components(ds: xr.Dataset) -> xr.Dataset:
    """Directions as unit vectors (``*__sin``, ``*__cos``) and currents as u/v, so that linear
    interpolation never averages 350° and 10° into 180°."""
    out = ds.copy()
    for var in _DIRECTIONS:
        if var in out:
            rad = np.radians(out[var])
            out[f"{var}__sin"], out[f"{var}__cos"] = np.sin(rad), np.cos(rad)
            out = out.drop_vars(var)
    if "current_speed" in out:
        rad = np.radians(out["current_dir"])
        out["current__u"] = out["current_speed"] * np.sin(rad)
        out["current__v"] = out["current_speed"] * np.cos(rad)
        out = out.drop_vars(["current_speed", "current_dir"])
    return out


def _from_components(ds: xr.Dataset) -> xr.Dataset:
    out = ds.copy()
    for var in _DIRECTIONS:
        if f"{var}__sin" in out:
            out[var] = np.degrees(np.arctan2(out[f"{var}__sin"], out[f"{var}__cos"])) % 360.0
            out = out.drop_vars([f"{var}__sin", f"{var}__cos"])
    if "current__u" in out:
        out["current_speed"] = np.hypot(out["current__u"], out["current__v"])
        out["current_dir"] = _going_to(out["current__u"], out["current__v"])
        out = out.drop_vars(["current__u", "current__v"])
    return out


def _renormalised(pairs) -> xr.DataArray:
    """Σ wᵢ·xᵢ / Σ wᵢ over the terms whose x is not NaN; NaN where none is."""
    num = sum(w * x.fillna(0.0) for w, x in pairs)
    den = sum(w * x.notnull() for w, x in pairs)
    return (num / den.where(den > 0)).where(den > 0)


def _interp_time(ds: xr.Dataset, target: np.ndarray) -> xr.Dataset:
    """Linear interpolation in time onto ``target`` (inside the range of ``ds.time``)."""
    source = ds["time"].values.astype("datetime64[ns]").astype(np.int64)
    points = target.astype("datetime64[ns]").astype(np.int64)
    if source.size == points.size and np.array_equal(source, points):
        return ds
    i0, w = _axis_weights(source, points)
    i1 = np.minimum(i0 + 1, source.size - 1)
    weight = xr.DataArray(w, dims="time")
    comp = _components(ds)
    lo = comp.isel(time=xr.DataArray(i0, dims="time")).drop_vars("time")
    hi = comp.isel(time=xr.DataArray(i1, dims="time")).drop_vars("time")
    out = xr.Dataset(
        {v: _renormalised([(1.0 - weight, lo[v]), (weight, hi[v])]) for v in comp.data_vars}
    ).assign_coords(time=target)
    return _from_components(out)


def _regrid(ds: xr.Dataset, latitude: np.ndarray, longitude: np.ndarray) -> xr.Dataset:
    """Bilinear regridding onto (latitude, longitude), NaN corners renormalised, NaN outside
    the source grid."""
    src_lat, src_lon = ds["latitude"].values, ds["longitude"].values
    if np.array_equal(src_lat, latitude) and np.array_equal(src_lon, longitude):
        return ds
    comp = _components(ds)
    axes = []
    for name, src, dst in (("latitude", src_lat, latitude), ("longitude", src_lon, longitude)):
        inside = (dst >= src[0]) & (dst <= src[-1])
        i0, w = _axis_weights(src, np.clip(dst, src[0], src[-1]))
        i1 = np.minimum(i0 + 1, src.size - 1)
        mask = xr.DataArray(inside, dims=name)
        axes.append((name, i0, i1, xr.DataArray(w, dims=name).where(mask)))
    (la, j0, j1, wy), (lo, i0, i1, wx) = axes
    pairs = []
    for jj, fy in ((j0, 1.0 - wy), (j1, wy)):
        for ii, fx in ((i0, 1.0 - wx), (i1, wx)):
            corner = comp.isel({la: xr.DataArray(jj, dims=la), lo: xr.DataArray(ii, dims=lo)})
            pairs.append((fy * fx, corner.drop_vars([la, lo])))
    out = xr.Dataset(
        {v: _renormalised([(w, c[v]) for w, c in pairs]) for v in comp.data_vars}
    ).assign_coords(latitude=latitude, longitude=longitude)
    return _from_components(out)


#: Bytes of primary-variable values :func:`_valid_times` loads at once (several files' worth;
#: 32 MiB: the open's peak memory stays within ~10 % of a blockwise reduction's).
_VALID_BATCH = 32 * 2**20


def _valid_mask(values: np.ndarray, time_axis: int) -> np.ndarray:
    """Per time stamp: is any value not NaN (an array of another kind is never null)."""
    if values.dtype.kind not in "fc":
        return np.ones(values.shape[time_axis], dtype=bool)
    others = tuple(k for k in range(values.ndim) if k != time_axis)
    valid = ~np.isnan(values)
    return valid.any(axis=others) if others else valid


def _valid_times(groups: Mapping[str, Sequence[xr.Dataset]], *,
                 scheduler: str = "threads") -> dict[str, dict[str, np.ndarray]]:
    """Per group and primary variable, a boolean per time stamp of the group's files (joined in
    their order): the variable has a value somewhere at that time.

    The files' primary variables are loaded together in batches of about 32 MiB (one dask
    pass each, in this process, with dask's ``scheduler``) and reduced with numpy: a reduction
    graph per file and variable would cost more than reading the values. A variable larger
    than a batch is reduced block by block instead.
    """
    items = []  # (group, variable, file index, DataArray)
    for name, datasets in groups.items():
        for var in _PRIMARY[name]:
            items.extend((name, var, i, ds[var]) for i, ds in enumerate(datasets))
    found: dict[tuple, np.ndarray] = {}

    def reduce(item, values):
        found[item[:3]] = _valid_mask(np.asarray(values), item[3].dims.index("time"))

    batch, size = [], 0
    for item in [*items, None]:
        nbytes = 0 if item is None else item[3].nbytes
        if batch and (item is None or size + nbytes > _VALID_BATCH):
            values = [it[3].data for it in batch]
            if any(_is_dask(v) for v in values):
                import dask

                # in this process: never a distributed default scheduler's workers
                values = dask.compute(*values, scheduler=scheduler, optimize_graph=False)
            for it, v in zip(batch, values, strict=True):
                reduce(it, v)
            batch, size = [], 0
        if item is None:
            break
        if nbytes > _VALID_BATCH:  # too big to hold: reduced blockwise by dask
            other = [d for d in item[3].dims if d != "time"]
            valid = item[3].notnull().any(dim=other) if other else item[3].notnull()
            import dask

            with dask.config.set(scheduler=scheduler):
                found[item[:3]] = np.asarray(valid.values, dtype=bool)
            continue
        batch.append(item)
        size += nbytes
    return {name: {var: np.concatenate([found[name, var, i] for i in range(len(datasets))])
                   for var in _PRIMARY[name]}
            for name, datasets in groups.items()}


def _file_masks(ds: xr.Dataset) -> dict[tuple[str, str], np.ndarray]:
    """Per (group, primary variable) of one file's groups, a boolean per time stamp: the
    variable has a value somewhere at that time (:func:`_valid_times` for one file, in this
    process's own scheduler, synchronously: a task on a worker of one thread)."""
    groups = {name: [ds] for name, variables in GROUPS.items()
              if all(v in ds for v in variables)}
    found = _valid_times(groups, scheduler="sync")
    return {(name, var): mask for name, masks in found.items() for var, mask in masks.items()}


def _remember_probes(probed: dict) -> None:
    """Take probe results found in another process (this machine's client) as this one's."""
    with _PROBE_LOCK:
        _PROBED.update(probed)


def read_file_task(item):
    """One file of :func:`open_metocean` with ``map_files``, where the call runs: ``(dataset
    or the reader's error, masks or the error finding them)``. ``item`` carries the probe
    results of this machine for the file, so that no child process probes it again."""
    path, format, chunks, probed = item
    _remember_probes(probed)
    try:
        ds = _read_metocean(path, format, chunks)
    except OwmError as exc:
        return exc, None
    try:
        return ds, _file_masks(ds)
    except Exception as exc:  # raised where the masks of every file are found
        return ds, exc


def replayed_reads(items: Sequence[tuple], results: Sequence[tuple]):
    """A ``map_files`` for :func:`open_metocean` that hands back ``results``: what a
    ``map_files`` returned for ``items`` elsewhere (the reading tasks of a cluster, whose
    results a worker holds), so that a second process opens the same files into the same
    dataset without reading them again. The probe results the items carry are remembered
    now, before :func:`open_metocean` probes: no child process probes those files again.
    Called with other items (other files, another order), it raises ``RuntimeError``."""
    items, results = list(items), list(results)
    for item in items:
        _remember_probes(item[3])

    def map_files(function, asked):
        if function is not read_file_task or [a[:3] for a in asked] != [i[:3] for i in items]:
            raise RuntimeError("replayed_reads: asked for other files than were read")
        return results

    return map_files


def cleared_items(paths, *, format="auto", chunks=None):
    """The files of :func:`open_metocean`, in order, as items of :func:`read_file_task` (what
    a ``map_files`` is given), each yielded as soon as the probe has cleared its file (a file
    without an HDF5 signature at once), up to the first file the probe refused: the items are
    then fewer than the paths, and that file (never opened anywhere) is the next one. A
    caller reading them elsewhere starts on the first files while the probe reads the others.
    The probe of every file should have been started (:func:`probe_many`): a file not probed
    yet is probed alone."""
    for p in (Path(p) for p in paths):
        key = _probe_key(p) if p.suffix.lower() not in (".csv", ".txt") else None
        if key is not None and _probe_all([key])[key] is not None:
            return
        yield (p, format, chunks, {key: None} if key else {})


def _read_mapped(paths: list[Path], format, chunks, map_files):
    """The files of :func:`open_metocean` read by ``map_files``: ``(opened, masks by file)``,
    errors raised in the order a read here would meet them."""
    items = list(cleared_items(paths, format=format, chunks=chunks))
    intact = [item[0] for item in items]
    done = list(map_files(read_file_task, items)) if items else []
    opened, masks = [], {}
    for p, (ds, found) in zip(intact, done, strict=True):
        if isinstance(ds, Exception):
            raise ds
        opened.append((p, ds))
        masks[p] = found
    if len(intact) < len(paths):
        # the reader raises the probe's finding in its words, without opening the file
        _read_metocean(paths[len(intact)], format, chunks)
    return opened, masks


def _join_masks(groups: Mapping[str, list[tuple[Path, xr.Dataset]]], masks: dict):
    """:func:`_valid_times` from masks found per file (:func:`_file_masks`)."""
    out = {}
    for name, parts in groups.items():
        for p, _ in parts:
            if isinstance(masks[p], Exception):
                raise masks[p]
        out[name] = {var: np.concatenate([masks[p][name, var] for p, _ in parts])
                     for var in _PRIMARY[name]}
    return out


def _sort_parts(parts: list[tuple[Path, xr.Dataset]], name: str):
    """The files that supply one group in time order, checked to join in time: no overlap, the
    same grid."""
    # each file's times and grid read once (through .variables: a DataArray per lookup cost
    # 0.3 s for 119 files, and every .values of an index is another copy)
    def described(part):
        v, dims = part[1].variables, part[1].dims
        return part, v["time"].values, [v[d].values if d in dims else None
                                        for d in (*_SPATIAL, "member")]

    ordered = sorted(map(described, parts), key=lambda d: d[1][0])
    for ((pa, _), ta, ga), ((pb, _), tb, gb) in itertools.pairwise(ordered):
        if tb[0] <= ta[-1]:
            raise DataFileError(
                f"metocean files '{_name(pa)}' and '{_name(pb)}' both give {name} at "
                f"{_timestamp(tb[0])}; expected one source per group and time"
            )
        for dim, a, b in zip((*_SPATIAL, "member"), ga, gb, strict=True):
            if (a is None) != (b is None) or (a is not None and not np.array_equal(a, b)):
                raise DataFileError(
                    f"metocean files '{_name(pa)}' and '{_name(pb)}' give {name} on different "
                    f"'{dim}' coordinates; expected the same grid to join them in time"
                )
    return [part for part, _, _ in ordered]


def _is_dask(array) -> bool:
    """Whether an array is lazy (dask), without importing dask: files opened eagerly (the
    forecast, the app's samples) never need it, and its import costs ~0.45 s of a start."""
    return hasattr(array, "__dask_graph__")


def _join_in_time(datasets: Sequence[xr.Dataset]) -> xr.Dataset:
    """``xarray.concat(datasets, dim="time")`` of datasets already checked to share their
    variables, dims and grid (:func:`_sort_parts`): each variable's arrays are joined directly
    (one ``dask.array.concatenate``), without xarray's alignment and merging of every file
    (4 s for 119 files). Anything else goes through ``xarray.concat``."""
    first = datasets[0]
    if len(datasets) == 1:
        return first
    names = list(first.data_vars)
    dims = {v: first.variables[v].dims for v in names}
    regular = all(
        list(d.data_vars) == names
        and all(d.variables[v].dims == dims[v] and "time" in dims[v] for v in names)
        and all("time" not in d.variables[k].dims for k in d.coords if k != "time")
        for d in datasets
    )
    if not regular:
        return xr.concat(list(datasets), dim="time")
    variables = {}
    for v in names:
        var = first.variables[v]
        arrays = [d.variables[v].data for d in datasets]
        axis = var.dims.index("time")
        if any(_is_dask(a) for a in arrays):
            import dask.array

            joined = dask.array.concatenate(arrays, axis=axis)
        else:
            joined = np.concatenate(arrays, axis=axis)
        variables[v] = xr.Variable(var.dims, joined, var.attrs, encoding=var.encoding)
    time = first.variables["time"]
    coords = {k: first.variables[k] for k in first.coords if k != "time"}
    coords["time"] = xr.Variable("time", np.concatenate([d.variables["time"].values
                                                         for d in datasets]),
                                 time.attrs, encoding=time.encoding)
    return xr.Dataset(variables, coords=coords, attrs=first.attrs)


def _concat_group(parts: list[tuple[Path, xr.Dataset]], name: str):
    """Concatenate in time the files that supply one group; return it and the file per time."""
    parts = _sort_parts(parts, name)
    files = np.concatenate([np.full(p[1].sizes["time"], i) for i, p in enumerate(parts)])
    return _join_in_time([p[1] for p in parts]), files, [p[0] for p in parts]


def _check_gaps(times, valid, files, paths, variable: str, max_gap: pd.Timedelta) -> None:
    """Raise naming file(s), variable and the first interval between valid records that is
    longer than ``max_gap``."""
    good = np.flatnonzero(valid)
    if good.size == 0:
        raise DataFileError(f"metocean file '{_name(paths[files[0]])}': variable "
                            f"'{variable}' has no valid value; expected data")  # fmt: skip
    t = times[good].astype("datetime64[ns]")
    step = np.diff(t)
    bad = np.flatnonzero(step > np.timedelta64(max_gap.value, "ns"))
    if bad.size:
        k = int(bad[0])
        fa, fb = paths[files[good[k]]], paths[files[good[k + 1]]]
        where = f"'{_name(fa)}'" if fa == fb else f"'{_name(fa)}' → '{_name(fb)}'"
        gap = pd.Timedelta(step[k])
        raise DataFileError(
            f"metocean file {where}: variable '{variable}' has a gap of {gap} from "
            f"{_timestamp(t[k])} to {_timestamp(t[k + 1])}; expected at most max_gap = {max_gap}"
        )


def open_metocean(paths, *, format="auto", time_step=None, max_gap=DEFAULT_MAX_GAP, fill=None,
                  chunks=None, map_files=None) -> xr.Dataset:  # fmt: skip
    """Open one or several metocean files as one standard metocean dataset.

    Parameters
    ----------
    paths : str, path-like or sequence of them
        Metocean files: CMEMS, ERA5, NORA3 (CSV or NetCDF) or the project's own schema. The
        NetCDF files' headers are first checked together in one child process
        (:func:`probe_netcdf`); each file is then opened once.
    format : {"auto", "owm_panel", "cmems", "era5", "nora3"}, default "auto"
        Format of every file; ``"auto"`` detects each file's format from its suffix, its
        ``owm_panel_schema`` attribute and its variable names.
    time_step : str or pandas.Timedelta, optional
        Step of a regular output time axis. By default the wave source's own time stamps are
        kept.
    max_gap : str or pandas.Timedelta, default 6 h
        Longest interval between two valid records of any source that is bridged by linear
        interpolation; a longer one is an error naming file, variable and gap.
    fill : mapping of str to float, optional
        Constant values for variables no file provides, e.g. ``{"water_level": 0.0,
        "current_speed": 0.0}`` (a zero current or wind speed also sets its direction to 0°).
        Without it a missing group is an error: no data never becomes a number silently.
    chunks : dict, optional
        Passed to :func:`xarray.open_dataset` (dask) for files too big for memory.
    map_files : callable, optional
        ``map_files(function, items)``: a list of ``function(item)`` computed elsewhere, e.g.
        on the workers of a Dask cluster that see these files
        (``lambda f, items: client.gather(client.map(f, items))``). Each file is then read,
        and its primary variables' valid times found, by one call (in parallel); the
        headers are still probed here first, and only intact files are handed out. The
        dataset, and any error, are those of a read in this process.

    Returns
    -------
    xarray.Dataset
        ``hs_sea, tp_sea, dir_sea, hs_swell, tp_swell, dir_swell, wind_speed, wind_dir,
        water_level, current_speed, current_dir`` on ``time`` and (``latitude``, ``longitude``)
        ascending, or ``time`` only for a point series; units and CF attributes from the
        nomenclature; attributes ``sources``, ``merge_rule``, ``conversions``, ``filled``,
        ``time_coverage_start`` and ``time_coverage_end``.

    Notes
    -----
    Merge rule (one rule, always the same):

    1. Every file supplies whole variable groups (:data:`GROUPS`: waves, wind, water level,
       currents). Several files supplying the same group are joined in time (monthly files);
       they must not overlap in time and must share their grid. Two different products giving
       the same group over the same period are an error: pass the one you want.
    2. A time stamp where a group's primary variable (Hs, wind speed, water level, current
       speed) is NaN everywhere is a missing record. Intervals between valid records longer
       than ``max_gap`` are an error; shorter ones are bridged linearly.
    3. The time axis is the wave source's time stamps (or a regular axis of ``time_step``),
       limited to the period every group covers. Every group is interpolated onto it linearly
       in time, directions as unit vectors, currents as u/v components.
    4. Space: the wave grid is the output grid. Other grids are regridded onto it bilinearly
       (NaN corners renormalised, NaN outside their coverage); point series apply uniformly.
       If the waves are a point series with a known position (NORA3), gridded sources are
       interpolated at that position.
    5. Land cells stay NaN; a calm partition (Hs = 0) may have NaN period and direction.
    """
    if isinstance(paths, str | os.PathLike):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("open_metocean: no file given; expected one path or a list of paths")
    if format != "auto" and format not in READERS:
        raise InputError(f"metocean format {format!r}; expected 'auto' or one of "
                         f"{', '.join(READERS)}")  # fmt: skip
    max_gap = _as_timedelta(max_gap, "max_gap")
    step = None if time_step is None else _as_timedelta(time_step, "time_step")
    fill = dict(fill or {})
    unknown = [k for k in fill if k not in STANDARD_VARIABLES]
    if unknown:
        raise InputError(f"fill variable '{unknown[0]}'; expected one of "
                         f"{', '.join(STANDARD_VARIABLES)}")  # fmt: skip

    # the crash guard of every NetCDF file in one child process, not one per file (the
    # readers then find the results cached and raise, in the order of the files)
    probe_many([p for p in paths if p.suffix.lower() not in (".csv", ".txt")])
    if map_files is None:
        opened, file_masks = [(path, _read_metocean(path, format, chunks)) for path in paths], None
    else:
        opened, file_masks = _read_mapped(paths, format, chunks, map_files)

    # files per group in time order; the first group whose files do not join stops here, and
    # its error is raised after the gaps of the groups before it were checked (as one by one)
    joined: list[tuple[str, object]] = []
    for name, variables in GROUPS.items():
        # (the selection keeps the file's attributes: no further copy)
        parts = [(p, d[list(variables)]) for p, d in opened
                 if all(v in d for v in variables)]  # fmt: skip
        if not parts:
            continue
        try:
            joined.append((name, _sort_parts(parts, name)))
        except DataFileError as exc:
            joined.append((name, exc))
            break
    # the valid time stamps of every group, all files read in one pass (or found per file
    # where they were read)
    kept_groups = {name: parts for name, parts in joined if not isinstance(parts, Exception)}
    if file_masks is None:
        masks = _valid_times({name: [d for _, d in parts] for name, parts in kept_groups.items()})
    else:
        masks = _join_masks(kept_groups, file_masks)
    groups = {}
    for name, parts in joined:
        if isinstance(parts, Exception):
            raise parts
        data, files, part_paths = _concat_group(parts, name)
        per_variable = masks[name]
        for variable, valid in per_variable.items():
            _check_gaps(data["time"].values, valid, files, part_paths, variable, max_gap)
        valid = np.logical_and.reduce(list(per_variable.values()))
        # all valid (the usual case): no fancy index, which adds a layer per block to the graph
        kept = data if valid.all() else data.isel(time=np.flatnonzero(valid))
        groups[name] = (kept, data, part_paths)
    if "waves" not in groups:
        raise DataFileError(
            f"metocean files {', '.join(_name(p) for p in paths)}: none gives wave heights; "
            "expected a wave source (CMEMS VHM0*, ERA5 swh/shww, NORA3 hs*)"
        )

    start = max(g[0]["time"].values[0] for g in groups.values())
    end = min(g[0]["time"].values[-1] for g in groups.values())
    if start > end:
        ranges = "; ".join(
            f"{k} {_timestamp(g[0]['time'].values[0])}–{_timestamp(g[0]['time'].values[-1])}"
            for k, g in groups.items()
        )
        raise DataFileError(f"metocean files {', '.join(_name(p) for p in paths)} share no "
                            f"period ({ranges}); expected overlapping times")  # fmt: skip
    if step is None:
        wave_times = groups["waves"][1]["time"].values
        target = wave_times[(wave_times >= start) & (wave_times <= end)]
    else:
        target = pd.date_range(pd.Timestamp(start), pd.Timestamp(end),
                               freq=step).to_numpy("datetime64[ns]")  # fmt: skip

    waves = groups["waves"][0]
    gridded = all(d in waves.dims for d in _SPATIAL)
    point = None
    if not gridded:
        info = groups["waves"][1].attrs
        if "point_longitude" in info:
            point = (np.array([info["point_latitude"]]), np.array([info["point_longitude"]]))

    merged = []
    for name, (data, _, part_paths) in groups.items():
        part = _interp_time(data, target)
        has_grid = all(d in part.dims for d in _SPATIAL)
        if gridded and has_grid:
            part = _regrid(part, waves["latitude"].values, waves["longitude"].values)
        elif not gridded and has_grid:
            if point is None:
                raise DataFileError(
                    f"metocean file '{_name(part_paths[0])}' gives {name} on a grid but the "
                    "wave point series has no position; expected a gridded wave source or a "
                    "wave file with its position"
                )
            part = _regrid(part, *point).isel(latitude=0, longitude=0, drop=True)
        merged.append(part)
    try:
        ds = xr.merge(merged, join="exact", combine_attrs="drop")
    except ValueError as exc:
        raise DataFileError(f"metocean files {', '.join(_name(p) for p in paths)} cannot be "
                            f"aligned ({str(exc).splitlines()[0]})") from None  # fmt: skip

    filled = []
    for name, variables in GROUPS.items():
        if name in groups:
            continue
        values = dict(fill)
        for speed, direction in (("wind_speed", "wind_dir"), ("current_speed", "current_dir")):
            if values.get(speed) == 0.0 and direction not in values:
                values[direction] = 0.0
        missing = [v for v in variables if v not in values]
        if missing:
            raise DataFileError(
                f"metocean files {', '.join(_name(p) for p in paths)}: none gives {name} "
                f"(variable '{missing[0]}'); expected a file with it or fill={{'{missing[0]}': "
                "value}"
            )
        for var in variables:
            ds[var] = xr.full_like(ds["hs_sea"], float(values[var]))
            filled.append(f"{var} = {float(values[var])}")

    if gridded:
        # a point series applies uniformly: broadcast it over the wave grid (numpy views)
        for var in STANDARD_VARIABLES:
            ds[var] = ds[var].broadcast_like(ds["hs_sea"])
        ds = ds.transpose(*[d for d in ("member", "time", *_SPATIAL) if d in ds.dims])
    ds = ds[list(STANDARD_VARIABLES)]
    notes = [f"{_name(p)}: {d.attrs['conversions']}" for p, d in opened
             if d.attrs.get("conversions")]  # fmt: skip
    ds.attrs = {
        "title": "owm_panel standard metocean dataset",
        "sources": "; ".join(
            f"{k}: " + ", ".join(f"{_name(p)} ({d.attrs['source_format']})"
                                 for p, d in opened if p in g[2])
            for k, g in groups.items()
        ),
        "merge_rule": (
            "time axis of the wave source"
            + ("" if step is None else f" resampled every {step}")
            + " within the period all sources cover; linear in time (directions as unit vectors,"
            f" currents as u/v), gaps up to {max_gap} bridged; other grids regridded bilinearly"
            " onto the wave grid, point series applied uniformly"
        ),
        "conversions": " | ".join(notes),
        "filled": "; ".join(filled),
        "time_coverage_start": _timestamp(target[0]),
        "time_coverage_end": _timestamp(target[-1]),
    }
    for key in ("point_longitude", "point_latitude"):
        if not gridded and key in groups["waves"][1].attrs:
            ds.attrs[key] = groups["waves"][1].attrs[key]
    return set_attributes(ds)


# --------------------------------------------------------------------------------------------
# writing


def _atomic_to_netcdf(ds: xr.Dataset, path, encoding: dict) -> Path:
    """Write to a temporary file in the target folder, then move it in place."""
    path = Path(path)
    if not path.parent.is_dir():
        raise DataFileError(f"output file '{path}': folder '{path.parent}' does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _check_standard(ds: xr.Dataset, what: str, variables: Sequence[str]) -> None:
    missing = [v for v in variables if v not in ds.data_vars]
    if missing:
        raise InputError(f"{what}: dataset has no variable '{missing[0]}'; expected "
                         f"{', '.join(variables)}")  # fmt: skip
    for dim in _SPATIAL:
        if dim in ds.dims:
            values = ds[dim].values
            if values.size > 1 and not np.all(np.diff(values) > 0):
                raise InputError(f"{what}: coordinate '{dim}' is not strictly ascending")
    if "longitude" in ds.dims:
        lon = ds["longitude"].values
        if lon.min() < -180.0 or lon.max() >= 180.0:
            raise InputError(f"{what}: longitude spans {lon.min()}–{lon.max()}; expected "
                             "values in [-180, 180)")  # fmt: skip


def write_metocean(ds: xr.Dataset, path) -> Path:
    """Write a standard metocean dataset in the project's own schema, atomically.

    Parameters
    ----------
    ds : xarray.Dataset
        Standard metocean dataset (as :func:`open_metocean` returns).
    path : str or path-like
        Output NetCDF file; replaced atomically (temporary file + :func:`os.replace`).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    _check_standard(ds, "write_metocean", STANDARD_VARIABLES)
    if "time" in ds.dims:
        _check_times(ds["time"].values, path)
    out = set_attributes(ds[list(STANDARD_VARIABLES)].astype(np.float64))
    out.attrs = {**ds.attrs, "owm_panel_schema": SCHEMA}
    encoding = {v: {"zlib": True, "complevel": 4, "_FillValue": np.nan} for v in out.data_vars}
    encoding["time"] = {"units": "seconds since 1970-01-01", "dtype": "int64",
                        "calendar": "proleptic_gregorian"}  # fmt: skip
    return _atomic_to_netcdf(out, path, encoding)


# --------------------------------------------------------------------------------------------
# bathymetry

_BATHYMETRY_NAMES = ("elevation", "depth", "bathymetry", "z", "DEPTH", "Band1", "altitude")


def open_bathymetry(path, *, chunks=None) -> xr.Dataset:
    """Open a bathymetry grid (GEBCO/EMODnet-style NetCDF or the project's own schema).

    Parameters
    ----------
    path : str or path-like
        NetCDF with ``elevation`` (negative below sea level, GEBCO/EMODnet), or a depth variable
        (``depth``, ``bathymetry``, ``z``, …) positive down, on ``lat``/``lon`` or
        ``latitude``/``longitude``. The sign is read from the attribute ``positive``
        (``"up"``/``"down"``) when present, otherwise from the name (``elevation``, ``z``,
        ``altitude``, ``Band1``: up; ``depth``, ``bathymetry``: down).
    chunks : dict, optional
        Passed to :func:`xarray.open_dataset`.

    Returns
    -------
    xarray.Dataset
        ``elevation`` [m] (negative below mean sea level) on (``latitude``, ``longitude``),
        both ascending, longitude in [−180, 180); attributes ``source_file`` and
        ``sign_convention``.
    """
    path = Path(path)
    ds = _open_netcdf(path, chunks=chunks, kind="bathymetry")
    schema = ds.attrs.get("owm_panel_schema")
    if schema is not None and schema != BATHYMETRY_SCHEMA:
        raise DataFileError(f"bathymetry file '{path.name}': owm_panel_schema is {schema!r}; "
                            f"expected '{BATHYMETRY_SCHEMA}'")  # fmt: skip
    renames = {o: n for o, n in (("lat", "latitude"), ("lon", "longitude"), ("y", "latitude"),
                                 ("x", "longitude"))
               if o in ds.variables and n not in ds.variables}  # fmt: skip
    ds = ds.rename(renames)
    name = next((n for n in _BATHYMETRY_NAMES if n in ds.data_vars), None)
    if name is None:
        raise DataFileError(f"bathymetry file '{path.name}': has no variable "
                            f"{', '.join(_BATHYMETRY_NAMES)} (variables {list(ds.data_vars)}); "
                            "expected one of them")  # fmt: skip
    da = ds[name]
    if set(da.dims) != set(_SPATIAL):
        raise DataFileError(f"bathymetry file '{path.name}': variable '{name}' has dims "
                            f"{da.dims}; expected (latitude, longitude)")  # fmt: skip
    positive = str(da.attrs.get("positive", "")).strip().lower()
    if positive not in ("", "up", "down"):
        raise DataFileError(f"bathymetry file '{path.name}': variable '{name}' has positive = "
                            f"'{positive}'; expected 'up' or 'down'")  # fmt: skip
    if not positive:
        positive = "down" if name in ("depth", "bathymetry", "DEPTH") else "up"
    values = _convert_units(da, "m", path=path, variable=name, notes=[], kind="bathymetry")
    elevation = values if positive == "up" else -values
    out = xr.Dataset({"elevation": elevation.transpose(*_SPATIAL)})
    for dim in _SPATIAL:
        coord = np.asarray(ds[dim].values, dtype=np.float64)
        if dim == "longitude" and (coord.max() >= 180.0 or coord.min() < -180.0):
            coord = ((coord + 180.0) % 360.0) - 180.0
        out = out.assign_coords({dim: coord})
        if coord.size > 1 and not np.all(np.diff(coord) > 0):
            out = out.sortby(dim)
        coord = out[dim].values
        if coord.size < 2 or not np.all(np.diff(coord) > 0):
            raise DataFileError(f"bathymetry file '{path.name}': '{dim}' has {coord.size} "
                                "values or duplicates; expected at least 2 unique values")
    out.attrs = {
        "source_file": str(path.resolve()),
        "sign_convention": f"'{name}' read as positive {positive}",
        **{k: v for k, v in ds.attrs.items() if k in ("title", "synthetic", "provenance",
                                                       "history", "source")},
    }  # fmt: skip
    return set_attributes(out)


def write_bathymetry(ds: xr.Dataset, path) -> Path:
    """Write a bathymetry dataset in the project's own schema (``bathymetry/1``), atomically.

    Parameters
    ----------
    ds : xarray.Dataset
        ``elevation`` [m] on (``latitude``, ``longitude``), both ascending.
    path : str or path-like
        Output NetCDF file.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    _check_standard(ds, "write_bathymetry", ("elevation",))
    if set(ds["elevation"].dims) != set(_SPATIAL):
        raise InputError(f"write_bathymetry: 'elevation' has dims {ds['elevation'].dims}; "
                         "expected (latitude, longitude)")  # fmt: skip
    out = set_attributes(ds[["elevation"]].transpose(*_SPATIAL).astype(np.float64))
    out["elevation"].attrs["positive"] = "up"
    out.attrs = {**ds.attrs, "owm_panel_schema": BATHYMETRY_SCHEMA}
    encoding = {"elevation": {"zlib": True, "complevel": 4, "_FillValue": np.nan}}
    return _atomic_to_netcdf(out, path, encoding)


# --------------------------------------------------------------------------------------------
# sampling


def _axis_weights(coord: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower bracketing index i and weight w ∈ [0, 1] of ``x`` on an ascending ``coord``
    (:class:`owm_panel.grids.Axis`, for one set of points)."""
    return grids.Axis(coord).weights(x)


def _utc_naive(index: pd.DatetimeIndex) -> pd.DatetimeIndex:
    return index if index.tz is None else index.tz_convert("UTC").tz_localize(None)


def _time_ns(values, what: str) -> np.ndarray:
    """Point times as int64 nanoseconds since 1970 (UTC)."""
    if isinstance(values, xr.DataArray):
        values = values.values
    if isinstance(values, np.ndarray) and values.dtype.kind == "M":
        out = values.astype("datetime64[ns]").ravel()
    else:
        try:
            index = _utc_naive(pd.DatetimeIndex(np.atleast_1d(values)))
        except (TypeError, ValueError):
            raise InputError(f"{what}: cannot be read as times; expected datetime64 values") \
                from None
        out = index.to_numpy(dtype="datetime64[ns]")
    if np.isnat(out).any():
        k = int(np.flatnonzero(np.isnat(out))[0])
        raise InputError(f"{what}: point {k} has no time (NaT); expected valid times")
    return out.astype(np.int64)


def _float_points(values, what: str, n: int) -> np.ndarray:
    out = np.asarray(values, dtype=np.float64).ravel()
    if out.size != n:
        raise InputError(f"{what}: {out.size} values; expected {n} (one per point)")
    if not np.isfinite(out).all():
        k = int(np.flatnonzero(~np.isfinite(out))[0])
        raise InputError(f"{what}: point {k} is {out[k]}; expected a finite value")
    return out


def _describe_coverage(cov: Mapping) -> str:
    parts = []
    if "time" in cov:
        parts.append(f"time {_timestamp(cov['time'][0])} – {_timestamp(cov['time'][1])}")
    if "longitude" in cov:
        parts.append(f"lon {cov['longitude'][0]:.4f} – {cov['longitude'][1]:.4f}")
    if "latitude" in cov:
        parts.append(f"lat {cov['latitude'][0]:.4f} – {cov['latitude'][1]:.4f}")
    return ", ".join(parts)


def coverage(ds: xr.Dataset) -> dict:
    """Coverage of a metocean or bathymetry dataset.

    Returns
    -------
    dict
        ``{"time": (first, last)}`` as numpy datetime64 and ``{"longitude": (min, max),
        "latitude": (min, max)}`` [°] for the dims the dataset has.
    """
    out = {}
    if "time" in ds.dims:
        out["time"] = (ds["time"].values[0], ds["time"].values[-1])
    for dim in ("longitude", "latitude"):
        if dim in ds.dims:
            out[dim] = (float(ds[dim].values[0]), float(ds[dim].values[-1]))
    return out


def _check_inside(label: str, cov: Mapping, time=None, lon=None, lat=None) -> None:
    """Raise :class:`CoverageError` naming the first point outside ``cov``."""
    outside = None
    for key, values in (("time", time), ("longitude", lon), ("latitude", lat)):
        if values is None or key not in cov:
            continue
        lo, hi = cov[key]
        if key == "time":
            lo, hi = (np.datetime64(v, "ns").astype(np.int64) for v in (lo, hi))
        bad = (values < lo) | (values > hi)
        outside = bad if outside is None else (outside | bad)
    if outside is None or not outside.any():
        return
    k = int(np.flatnonzero(outside)[0])
    where = []
    if time is not None:
        where.append(f"time {_timestamp(np.datetime64(int(time[k]), 'ns'))}")
    if lon is not None:
        where.append(f"lon {lon[k]:.5f}")
    if lat is not None:
        where.append(f"lat {lat[k]:.5f}")
    raise CoverageError(f"point {k} ({', '.join(where)}) is outside the {label} coverage "
                        f"({_describe_coverage(cov)}); {int(outside.sum())} of {outside.size} "
                        "points are outside")  # fmt: skip


def _label(ds: xr.Dataset, what: str) -> str:
    if ds.attrs.get("source_file"):
        return f"{what} data ({Path(ds.attrs['source_file']).name})"
    if ds.attrs.get("sources"):
        return f"{what} data ({ds.attrs['sources']})"
    return f"{what} data"


def _stack_layers(slab: xr.Dataset, names: Sequence[str], lead: Sequence[str]):
    """The slab's interpolation layers as gather tables, and where each layer is.

    Returns ``(tables, layout)``: C-contiguous (n_cells, k) arrays, C-ordered over ``lead``,
    each of one precision and of a fast gather row (:func:`owm_panel.grids.split_widths`), and
    ``{layer: [(table, column), …]}`` with one entry per member. Directions become (sin, cos)
    layers in :data:`_COMPONENT_DTYPE` and currents (u, v) layers, here, on the slab only; the
    other layers stay float64. Variables lacking a dimension (a point series merged by hand)
    are broadcast; a member dimension multiplies the layers (layer = variable × member)."""
    data = [slab[name] for name in names]
    if any(da.dims != tuple(lead) for da in data):
        data = xr.broadcast(*data)
    columns = {}
    for name, da in zip(names, data, strict=True):
        extra = [d for d in da.dims if d not in lead]
        arr = np.asarray(da.transpose(*lead, *extra).values, dtype=np.float64)
        columns[name] = arr.reshape(-1, int(np.prod(arr.shape[len(lead) :], dtype=int)))
    n_cells, per = columns[names[0]].shape
    layer_names = _component_names(names)
    tables, layout = [], {}
    for dtype in (np.dtype(np.float64), np.dtype(_COMPONENT_DTYPE)):
        members = [k for k in layer_names if (_is_component(k) == (dtype != np.float64))]
        where = []
        for width in grids.split_widths(len(members) * per, dtype.itemsize):
            where += [(len(tables), c) for c in range(width)]
            tables.append(np.empty((n_cells, width), dtype=dtype))
        for k, layer in enumerate(members):
            layout[layer] = where[k * per : (k + 1) * per]

    def column(layer):
        """Write target of a layer: (n_cells, per) view, or a buffer copied by ``done``."""
        where = layout[layer]
        t, c = where[0]
        if all(w == (t, c + j) for j, w in enumerate(where)):
            return tables[t][:, c : c + per], None
        return np.empty((n_cells, per), dtype=tables[t].dtype), where

    def put(layer, fill):
        target, where = column(layer)
        fill(target)
        for j, (t, c) in enumerate(where or ()):
            tables[t][:, c] = target[:, j]

    def radians(degrees):
        # within ±π before rounding to float32, so that −10° and 350° give the same vector
        rad = np.radians(degrees)
        np.subtract(rad, 2.0 * np.pi, out=rad, where=rad > np.pi)
        return rad.astype(_COMPONENT_DTYPE)

    for name in names:
        if name in _DIRECTIONS:
            rad = radians(columns[name])
            put(f"{name}__sin", lambda out, rad=rad: np.sin(rad, out=out))
            put(f"{name}__cos", lambda out, rad=rad: np.cos(rad, out=out))
        elif name == "current_speed":  # float64: the speed through the water needs it
            rad = np.radians(columns["current_dir"])
            speed = columns["current_speed"]
            put("current__u", lambda out, s=speed, r=rad: np.multiply(s, np.sin(r), out=out))
            put("current__v", lambda out, s=speed, r=rad: np.multiply(s, np.cos(r), out=out))
        elif name != "current_dir":
            put(name, lambda out, v=columns[name]: np.copyto(out, v))
    return tables, layout


def _is_component(layer: str) -> bool:
    """A direction unit-vector layer (see _COMPONENT_DTYPE)."""
    return layer.endswith(("__sin", "__cos"))


def _component_names(names: Sequence[str]) -> list[str]:
    """Names of the interpolated layers of ``names`` (as :func:`_components` makes them)."""
    out = []
    for name in names:
        if name in _DIRECTIONS:
            out += [f"{name}__sin", f"{name}__cos"]
        elif name in ("current_speed", "current_dir"):
            out += [c for c in ("current__u", "current__v") if c not in out]
        else:
            out.append(name)
    return out


_DERIVED = ("hs", "depth")
#: Precision of the direction unit-vector layers (sin, cos of dir_sea, dir_swell, wind_dir):
#: they only rebuild a direction (atan2), so float32 costs ~1e-5° while cutting the gather's
#: memory traffic. Every other layer (Hs, Tp, wind speed, water level, current u/v) stays
#: float64: a value on a node must come back exactly (0.6 m, not 0.60000002 m), and the speed
#: through the water is the speed over ground minus the current to ~1e-15.
_COMPONENT_DTYPE = np.float32


def sample(metocean: xr.Dataset, points_time, points_lon=None, points_lat=None, *,
           bathymetry: xr.Dataset | None = None, variables=None) -> dict:  # fmt: skip
    """Sample the standard metocean dataset (and a bathymetry) at many points at once.

    Parameters
    ----------
    metocean : xarray.Dataset
        Standard metocean dataset (numpy- or dask-backed).
    points_time : array-like of datetime64
        Time of each point (UTC; time-zone-aware values are converted to UTC).
    points_lon, points_lat : array-like of float, optional
        Position of each point [°E, °N]; required unless ``metocean`` is a point series (then
        they are only checked against the bathymetry).
    bathymetry : xarray.Dataset, optional
        Grid from :func:`open_bathymetry`; adds ``depth`` = still-water depth + water level [m].
    variables : sequence of str, optional
        Names to return (standard variables, ``"hs"`` for the total √(Hs_sea² + Hs_swell²),
        ``"depth"``); default every standard variable (and ``depth`` with a bathymetry).

    Returns
    -------
    dict of str to numpy.ndarray
        One float64 array per name, shape ``(n_points,)``, or ``(n_member, n_points)`` for an
        ensemble. NaN where no corner of the point's cell has data (land): such states are
        ``unknown``, never feasible.

    Raises
    ------
    CoverageError
        A point outside the data's time or space coverage (names the first such point and the
        coverage).

    Notes
    -----
    Linear in time and space (trilinear on a grid, linear in time for a point series) on a
    rectilinear grid of any spacing:

    .. math:: x(p) = \\frac{\\sum_c w_c(p)\\, x_c}{\\sum_{c\\,:\\,x_c \\ne \\mathrm{NaN}} w_c(p)}

    with :math:`w_c` the products of the per-axis weights (1 − w, w) of the 2ᵈ corners :math:`c`
    and NaN corners (land) left out. Directions are interpolated as unit vectors
    (sin θ, cos θ) and turned back with atan2, currents as (u, v) components. Index and weight
    arithmetic is done once per axis; only the slab of times and cells the points need is
    loaded (computed if the dataset is dask-backed).
    """
    times = _time_ns(points_time, "points_time")
    n = times.size
    lon = None if points_lon is None else _float_points(points_lon, "points_lon", n)
    lat = None if points_lat is None else _float_points(points_lat, "points_lat", n)
    sampler = Sampler(metocean, bathymetry=bathymetry, variables=variables,
                      window=(times, lon, lat))  # fmt: skip
    return sampler(times, lon, lat)


class Sampler:
    """Repeated sampling of one metocean dataset: its interpolation layers stacked once.

    :func:`sample` builds one for the slab of times and cells its points need; a time loop
    (agents whose speed adapts step by step) keeps one over the whole dataset and calls it every
    step, paying the xarray work once. Same arguments, results and errors as :func:`sample`.

    Parameters
    ----------
    metocean, bathymetry, variables :
        As :func:`sample`.
    window : tuple (times, lon, lat), optional
        Load only the slab these points need; default the whole dataset (into memory).
    """

    def __init__(self, metocean: xr.Dataset, *, bathymetry=None, variables=None, window=None):
        self.names = _requested(metocean, variables, bathymetry is not None)
        self.gridded = all(d in metocean.dims for d in _SPATIAL)
        self.bathymetry = bathymetry
        self.label = _label(metocean, "metocean")
        self.coverage = coverage(metocean)
        self.member = metocean.sizes.get("member", 1) if "member" in metocean.dims else None
        names = self.names
        needed = [v for v in STANDARD_VARIABLES if v in names]
        if "hs" in names:
            needed += [v for v in ("hs_sea", "hs_swell") if v not in needed]
        if "depth" in names and "water_level" not in needed:
            needed.append("water_level")
        if "current_speed" in needed or "current_dir" in needed:
            needed += [v for v in ("current_speed", "current_dir") if v not in needed]
        self.needed = needed
        coords = [("time", metocean["time"].values.astype("datetime64[ns]").astype(np.int64))]
        if self.gridded:
            coords += [("latitude", metocean["latitude"].values.astype(np.float64)),
                       ("longitude", metocean["longitude"].values.astype(np.float64))]
        sel = {}
        if window is not None and window[0].size:
            times, lon, lat = window
            self._check(times, lon, lat)
            for (dim, coord), x in zip(coords, (times, lat, lon), strict=False):
                # the slab's bounds follow from the extreme points alone
                i, _ = _axis_weights(coord, np.array([x.min(), x.max()]))
                sel[dim] = slice(int(i[0]), min(int(i[1]) + 2, coord.size))
        self.coords = [(dim, coord[sel.get(dim, slice(None))]) for dim, coord in coords]
        self.axes = [grids.Axis(coord) for _, coord in self.coords]
        self.shape = [c.size for _, c in self.coords]
        slab = metocean[needed].isel(sel).compute()
        # tables of fast gather rows per precision; a layer's rows (one per member) are found
        # through self._layout
        self.tables, self._layout = _stack_layers(slab, needed, [d for d, _ in self.coords])
        self.stencil_bad = grids.stencil_has_nan(self.tables, self.shape)
        self._depth = None
        if bathymetry is not None:
            if window is not None and window[0].size:
                self._depth = _DepthGrid(bathymetry, window[1], window[2])
            elif bathymetry["elevation"].size <= _WHOLE_BATHYMETRY:
                self._depth = _DepthGrid(bathymetry)

    def _layer(self, values: list, layer: str) -> np.ndarray:
        """(n_member or 1, n_points) rows of one layer in the output of grids.multilinear."""
        where = self._layout[layer]
        t, r = where[0]
        if all(w == (t, r + k) for k, w in enumerate(where)):
            return values[t][r : r + len(where)]
        return np.stack([values[t][r] for t, r in where])

    def _positions_inside(self, times, lon, lat) -> bool:
        """:meth:`_check` for times and (distinct) positions of different lengths: False if
        a point is outside a coverage (then checked again point by point, for the message)."""
        if (self.gridded or self.bathymetry is not None) and (lon is None or lat is None):
            self._check(times, lon, lat)  # raises the usual error
        try:
            _check_inside(self.label, self.coverage, times)
            if self.gridded:
                _check_inside(self.label, self.coverage, lon=lon, lat=lat)
            if self._depth is not None:
                _check_inside(self._depth.label, self._depth.coverage, lon=lon, lat=lat)
            elif self.bathymetry is not None:
                _check_inside(_label(self.bathymetry, "bathymetry"), coverage(self.bathymetry),
                              lon=lon, lat=lat)
        except CoverageError:
            return False
        return True

    def _check(self, times, lon, lat):
        if self.gridded and (lon is None or lat is None):
            raise InputError("sample: the metocean dataset is gridded; expected points_lon and "
                             "points_lat")  # fmt: skip
        if self.bathymetry is not None and (lon is None or lat is None):
            raise InputError("sample: a bathymetry needs points_lon and points_lat")
        _check_inside(self.label, self.coverage, times, lon if self.gridded else None,
                      lat if self.gridded else None)  # fmt: skip

    def __call__(self, points_time, points_lon=None, points_lat=None, *, at=None) -> dict:
        """Sample at many points: arguments, results and errors as :func:`sample`.

        Parameters
        ----------
        points_time, points_lon, points_lat :
            As :func:`sample` [datetime64, °E, °N]; with ``at``, ``points_lon`` and
            ``points_lat`` hold the distinct positions of the points instead.
        at : array-like of int, optional
            Position of each point, an index into ``points_lon`` and ``points_lat``. Vessels
            on a route pass the same few hundred places again and again: the spatial weights
            and the depth are then found once per position. Same results.
        """
        times = _time_ns(points_time, "points_time")
        n = times.size
        if at is not None:
            at = np.asarray(at, dtype=np.intp).ravel()
            if at.size != n:
                raise InputError(f"at: {at.size} positions; expected {n} (one per point)")
            lon, lat = (None if v is None else _float_points(v, what, np.size(v))
                        for v, what in ((points_lon, "points_lon"), (points_lat, "points_lat")))
            if not self._positions_inside(times, lon, lat):
                # the error names the first point outside, as without ``at``
                return self(points_time, *(None if v is None else v[at] for v in (lon, lat)))
        else:
            lon = None if points_lon is None else _float_points(points_lon, "points_lon", n)
            lat = None if points_lat is None else _float_points(points_lat, "points_lat", n)
            self._check(times, lon, lat)
        names, member = self.names, self.member
        if n == 0:
            shape = (0,) if member is None else (member, 0)
            return {name: np.empty(shape) for name in names}
        index, weight = [], []
        for k, (axis, x) in enumerate(zip(self.axes, (times, lat, lon), strict=False)):
            i, w = axis.weights(x)
            if k and at is not None:  # a spatial axis, per position: to the points
                i, w = i.take(at), w.take(at)
            index.append(i)
            weight.append(w)
        values = grids.multilinear(self.tables, self.shape, index, weight,
                                   stencil_bad=self.stencil_bad)  # fmt: skip
        layers = {layer: self._layer(values, layer) for layer in self._layout}
        out = {}
        for var in self.needed:
            if var in _DIRECTIONS:
                out[var] = _bearing32(layers[f"{var}__sin"], layers[f"{var}__cos"])
            elif var == "current_speed":
                u, v = layers["current__u"], layers["current__v"]
                out["current_dir"] = _going_to(u, v)
                out[var] = np.sqrt(u * u + v * v)
            elif var != "current_dir":
                out[var] = layers[var]
        if "hs" in names:
            out["hs"] = np.hypot(out["hs_sea"], out["hs_swell"])
        if self.bathymetry is not None:
            still = (self._depth(lon, lat) if self._depth is not None
                     else still_water_depth(self.bathymetry, lon, lat))  # fmt: skip
            out["depth"] = (still if at is None else still.take(at)) + out["water_level"]
        # the layers are contiguous rows of the (layers × points) buffers: no copy
        return {name: np.ascontiguousarray(out[name][0] if member is None else out[name])
                for name in names}  # fmt: skip


#: Largest bathymetry [cells] a Sampler without a window keeps in memory (else: per call).
_WHOLE_BATHYMETRY = 1 << 24


class _DepthGrid:
    """Still-water depth (−elevation) on a bathymetry slab, bilinear: prepared once, sampled
    many times (:func:`still_water_depth`)."""

    def __init__(self, bathymetry: xr.Dataset, lon=None, lat=None):
        self.label = _label(bathymetry, "bathymetry")
        self.coverage = coverage(bathymetry)
        sel, self.axes = {}, []
        for dim, x in (("latitude", lat), ("longitude", lon)):
            coord = bathymetry[dim].values.astype(np.float64)
            lo, hi = 0, coord.size
            if x is not None and np.size(x):
                # the slab's bounds follow from the extreme points alone
                i, _ = grids.Axis(coord).weights(np.array([np.min(x), np.max(x)], dtype=np.float64))
                lo, hi = int(i[0]), min(int(i[1]) + 2, coord.size)
            sel[dim] = slice(lo, hi)
            self.axes.append(grids.Axis(coord[lo:hi]))
        grid = -np.asarray(bathymetry["elevation"].isel(sel).transpose(*_SPATIAL).values,
                           dtype=np.float64)  # fmt: skip
        self.shape = grid.shape
        self.grid = grid.reshape(-1, 1)
        self.stencil_bad = grids.stencil_has_nan(self.grid, self.shape)

    def __call__(self, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
        _check_inside(self.label, self.coverage, lon=lon, lat=lat)
        index, weight = zip(*(a.weights(x) for a, x in zip(self.axes, (lat, lon), strict=True)),
                            strict=True)  # fmt: skip
        return grids.multilinear(self.grid, self.shape, index, weight,
                                 stencil_bad=self.stencil_bad)[0]  # fmt: skip


def _requested(metocean: xr.Dataset, variables, with_depth: bool) -> list[str]:
    if variables is None:
        names = [v for v in STANDARD_VARIABLES if v in metocean.data_vars]
        return names + (["depth"] if with_depth else [])
    if isinstance(variables, str):
        variables = [variables]
    names = list(dict.fromkeys(variables))
    for name in names:
        if name not in STANDARD_VARIABLES and name not in _DERIVED:
            raise InputError(f"sample: variable '{name}'; expected one of "
                             f"{', '.join(STANDARD_VARIABLES + _DERIVED)}")  # fmt: skip
        if name == "depth" and not with_depth:
            raise InputError("sample: variable 'depth' needs a bathymetry")
    required = {v for n in names for v in ({"hs": ("hs_sea", "hs_swell"),
                                           "depth": ("water_level",)}.get(n, (n,)))}  # fmt: skip
    missing = [v for v in STANDARD_VARIABLES if v in required and v not in metocean.data_vars]
    if missing:
        raise InputError(f"sample: the metocean dataset has no variable '{missing[0]}'; "
                         f"it has {', '.join(metocean.data_vars)}")  # fmt: skip
    return names


def still_water_depth(bathymetry: xr.Dataset, lon, lat) -> np.ndarray:
    """Still-water depth below mean sea level at many points, −elevation interpolated. [m]

    Parameters
    ----------
    bathymetry : xarray.Dataset
        Grid from :func:`open_bathymetry`.
    lon, lat : array-like of float
        Positions [°E, °N].

    Returns
    -------
    numpy.ndarray
        Bilinear still-water depth (positive in water, ≤ 0 on land); NaN where no corner of the
        cell has data.

    Raises
    ------
    CoverageError
        A point outside the grid.
    """
    lon = _float_points(lon, "lon", np.size(lon))
    lat = _float_points(lat, "lat", lon.size)
    _check_inside(_label(bathymetry, "bathymetry"), coverage(bathymetry), lon=lon, lat=lat)
    return _DepthGrid(bathymetry, lon, lat)(lon, lat)


def land_crossings(bathymetry: xr.Dataset, lon, lat) -> np.ndarray:
    """Which points are on land (still-water depth ≤ 0, or no bathymetry data).

    Parameters
    ----------
    bathymetry : xarray.Dataset
        Grid from :func:`open_bathymetry`.
    lon, lat : array-like of float
        Positions, e.g. a route densified to the grid spacing [°E, °N].

    Returns
    -------
    numpy.ndarray of bool
        True where the interpolated still-water depth is ≤ 0 or NaN (unknown is not water).
    """
    depth = still_water_depth(bathymetry, lon, lat)
    return ~(depth > 0.0)


def check_route_over_water(bathymetry: xr.Dataset, route, *, label: str = "route",
                           spacing_m: float = 50.0) -> None:
    """Raise :class:`RouteError` at the first point of a route over land or without depth.

    Parameters
    ----------
    bathymetry : xarray.Dataset
        Grid from :func:`open_bathymetry`.
    route : owm_panel.route.Route
        Waypoints; every leg is checked along its geodesic every ``spacing_m`` metres.
    label : str, default "route"
        Words naming the route in the message (e.g. the scenario and its key).
    spacing_m : float, default 50
        Distance between checked points, finer than the sample grids (≥ 130 m). [m]

    Notes
    -----
    Still water only (depth > 0 below mean sea level): a flat that dries at low water is
    caught per state during the simulation. NaN (no bathymetry data) is not water: it would
    make every state there unknown, so it is refused up front, with its place.
    """
    lons, lats, legs = [], [], []
    for i, d in enumerate(route.leg_lengths):
        n = max(int(np.ceil(d / spacing_m)), 1)
        inner = GEOD.npts(route.lon[i], route.lat[i], route.lon[i + 1], route.lat[i + 1], n - 1)
        pts = [(route.lon[i], route.lat[i]), *inner, (route.lon[i + 1], route.lat[i + 1])]
        lons += [p[0] for p in pts]
        lats += [p[1] for p in pts]
        legs += [i] * len(pts)
    lon, lat = np.asarray(lons, dtype=float), np.asarray(lats, dtype=float)
    check_route_in_grid(bathymetry, lon, lat, label=label)
    depth = still_water_depth(bathymetry, lon, lat)
    bad = ~(depth > 0.0)
    if not bad.any():
        return
    k = int(np.argmax(bad))
    i = legs[k]
    leg = (f"{label} leg {i} from ({route.lon[i]:g}, {route.lat[i]:g}) to "
           f"({route.lon[i + 1]:g}, {route.lat[i + 1]:g})")
    at = f"({lon[k]:.4f}° E, {lat[k]:.4f}° N)"
    name = Path(bathymetry.attrs.get("source_file", "<memory>")).name
    if np.isnan(depth[k]):
        raise RouteError(f"{leg} has no depth at {at} in bathymetry file '{name}' (NaN); "
                         "expected water all along the route")
    raise RouteError(f"{leg} crosses land at {at}: still-water depth {depth[k]:.2f} m in "
                     f"bathymetry file '{name}'; expected water all along the route")


def check_route_in_grid(dataset: xr.Dataset, lon, lat, *, label: str = "route") -> None:
    """Raise :class:`CoverageError` if a position lies outside a gridded dataset.

    Parameters
    ----------
    dataset : xarray.Dataset
        Standard metocean dataset or bathymetry; a point series covers every position.
    lon, lat : array-like of float
        Positions [°E, °N] (route waypoints, site, port).
    label : str, default "route"
        Word naming the positions in the message.
    """
    if not all(d in dataset.dims for d in _SPATIAL):
        return
    lon = _float_points(lon, f"{label} lon", np.size(lon))
    lat = _float_points(lat, f"{label} lat", lon.size)
    cov = {k: v for k, v in coverage(dataset).items() if k != "time"}
    try:
        _check_inside(_label(dataset, "grid"), cov, lon=lon, lat=lat)
    except CoverageError as exc:
        raise CoverageError(f"{label}: {exc}") from None


def check_period(dataset: xr.Dataset, start, end, *, label: str = "scenario period") -> None:
    """Raise :class:`CoverageError` unless [start, end] lies within the dataset's times.

    Parameters
    ----------
    dataset : xarray.Dataset
        Standard metocean dataset.
    start, end : datetime-like
        First and last time needed (UTC).
    label : str, default "scenario period"
        Words naming the period in the message.
    """
    first, last = coverage(dataset)["time"]
    t0, t1 = (_utc_naive(pd.DatetimeIndex([v])).to_numpy("datetime64[ns]")[0]
              for v in (start, end))  # fmt: skip
    if t0 < first or t1 > last:
        raise CoverageError(
            f"{label} {_timestamp(t0)} – {_timestamp(t1)} is not covered by the "
            f"{_label(dataset, 'metocean')} ({_timestamp(first)} – {_timestamp(last)})"
        )
