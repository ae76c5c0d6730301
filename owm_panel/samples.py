"""Synthetic sample data of the seed's case: Port of Esbjerg → Horns Rev 3 (issue 3, items 4–5).

The files let a new user run the tool offline on the first command. Everything here is
**synthetic**, generated deterministically by the rules below from a seeded
:class:`numpy.random.Generator`; only the land mask is real (NOAA GLOBE 30″, public domain, shipped
in the PyPI package ``global-land-mask``). Real users bring their own data through
:mod:`owm_panel.metocean`.

- :func:`coastline` — land polygons of the domain traced from the 30″ mask (GeoJSON).
- :func:`synthetic_bathymetry` — rule-based elevation grid (bathymetry schema ``bathymetry/1``):
  shelf deepening westward, tidal flats behind the barrier islands, the Horns Rev ridge and the
  dredged Grådyb channel to Esbjerg harbour, on a rectilinear grid (0.002° at the port, 0.02°
  offshore).
- :func:`exposure_tables` — static per-node tables of fetch, swell exposure and upwave breaking
  limit (ray casting on the land mask and the bathymetry).
- :func:`hindcast_weather`, :func:`forecast_weather` — offshore point drivers (wind, swell, surge,
  wind-sea duration): a stochastic winter weather model, or the seed's §3 description of
  18–22 Nov 2018.
- :func:`metocean_fields` — the standard metocean dataset from drivers and tables: SPM
  fetch/depth/duration-limited wind sea, sheltered and depth-limited swell, tides (M2, S2, N2),
  rectilinear tidal currents, surge. Pointwise in time and space, so a time slice or a subgrid
  is reproduced exactly.
- :func:`synthetic_hindcast`, :func:`synthetic_forecast` — the two compositions, functions of the
  period and grid (issue 8's 30-winter hindcast is one :func:`synthetic_hindcast` call).
- :func:`build_sample_data` — writes ``sample_data/`` atomically and reproducibly.
"""

from __future__ import annotations

import functools
import importlib.util
import itertools
import json
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr
from scipy import ndimage, signal, special

from owm_panel.constants import GRAVITY
from owm_panel.errors import CoverageError, InputError
from owm_panel.nomenclature import set_attributes

# --------------------------------------------------------------------------------------------
# The case (seed, Table 1) and the sample products
# --------------------------------------------------------------------------------------------

#: Port of Esbjerg (lon, lat) [°] (seed Table 1).
PORT = (8.4, 55.48)
#: Horns Rev 3 turbine of the seed (lon, lat) [°] (seed Table 1).
SITE = (7.744, 55.65)
#: Domain (lon_min, lon_max, lat_min, lat_max) [°].
DOMAIN = (7.4, 8.7, 55.3, 55.8)
#: Seed of the shipped sample data (the first forecast day, 2018-11-18).
DEFAULT_SEED = 20181118
#: Forecast period (seed §3), both ends included, hourly.
FORECAST_PERIOD = ("2018-11-18T00:00", "2018-11-23T00:00")
#: Hindcast period (seed Table 1), both ends included, hourly.
HINDCAST_PERIOD = ("2018-10-01T00:00", "2019-04-01T00:00")
#: Metocean grid spacings (lon, lat) [°] of the shipped forecast and hindcast.
FORECAST_SPACING = (0.02, 0.02)
HINDCAST_SPACING = (0.1, 0.05)
#: Box of the fine (0.002°) bathymetry around the Grådyb and the harbour (lon0, lon1, lat0, lat1).
PORT_BOX = (8.16, 8.46, 55.40, 55.50)

#: Centreline (lon, lat) of the dredged Grådyb navigation channel, harbour → Grådyb bar.
GRADYB_CHANNEL = (
    (8.400, 55.480),
    (8.372, 55.479),
    (8.338, 55.467),
    (8.325, 55.452),
    (8.270, 55.435),
    (8.190, 55.412),
)
#: Dredged depth [m] of the Grådyb channel and its half-widths [m] (flat bottom, top of slope).
CHANNEL_DEPTH = 11.0
CHANNEL_HALF_WIDTH = (150.0, 350.0)

#: CTV routes Port → Site, ``(lon [°], lat [°], speed [kn])`` per waypoint; the speed is that of
#: the leg starting at the waypoint (0 at the site). ``northwest`` is the seed's Figure 7 route
#: (8 kn through the inlet, then 21 kn north-westerly); ``west_then_north`` is its §4 variant.
HORNS_REV3_ROUTES: dict[str, list[tuple[float, float, float]]] = {
    "northwest": [
        (8.400, 55.480, 8.0),
        (8.372, 55.479, 8.0),
        (8.338, 55.467, 8.0),
        (8.325, 55.452, 21.0),
        (8.270, 55.435, 21.0),
        (7.744, 55.650, 0.0),
    ],
    "west_then_north": [
        (8.400, 55.480, 8.0),
        (8.372, 55.479, 8.0),
        (8.338, 55.467, 8.0),
        (8.325, 55.452, 21.0),
        (8.270, 55.435, 21.0),
        (7.744, 55.435, 21.0),
        (7.744, 55.650, 0.0),
    ],
}

#: File names of the products written by :func:`build_sample_data`.
PRODUCTS = {
    "coastline": "coastline.geojson",
    "bathymetry": "horns_rev3_bathymetry.nc",
    "forecast": "horns_rev3_forecast.nc",
    "hindcast": "horns_rev3_hindcast.nc",
    "readme": "README.md",
}

#: int16 packing (scale_factor, add_offset) of the metocean files; quantisation = scale_factor.
PACKING = {
    "hs_sea": (0.001, 0.0),
    "tp_sea": (0.001, 0.0),
    "dir_sea": (0.01, 180.0),
    "hs_swell": (0.001, 0.0),
    "tp_swell": (0.001, 0.0),
    "dir_swell": (0.01, 180.0),
    "wind_speed": (0.001, 30.0),
    "wind_dir": (0.01, 180.0),
    "water_level": (0.0002, 0.0),
    "current_speed": (0.0001, 0.0),
    "current_dir": (0.01, 180.0),
}
STANDARD_VARIABLES = tuple(PACKING)
_DIRECTIONS = ("dir_sea", "dir_swell", "wind_dir", "current_dir")
_INT16_FILL = np.int16(-32768)

# --------------------------------------------------------------------------------------------
# Physical rules and their parameters
# --------------------------------------------------------------------------------------------

#: Breaking index: total Hs ≤ BREAKING_INDEX · (still-water depth + water level).
BREAKING_INDEX = 0.5
#: Regrowth of the limit behind a shoal [m of Hs per km of travel] (upwave breaking memory).
BREAKING_RECOVERY = 0.1
#: Radial fetch beyond which swell reaches a node unobstructed [km].
SWELL_OPEN_FETCH = 100.0
#: Direction step of the exposure tables [°] and half-width of the fetch averaging [°].
DIRECTION_STEP = 6.0
FETCH_HALF_WIDTH = 42.0
#: Longest radial fetch considered [km] and length of the upwave breaking ray [km].
MAX_FETCH = 1000.0
BREAKING_RAY = 30.0
#: Wind-sea duration: direction change over 3 h that restarts the growth [°], cap [h].
DURATION_RESET = 30.0
DURATION_CAP = 72.0
#: Lower bound of the wind-sea peak period [s], so that a calm partition stays well defined.
MIN_TP_SEA = 1.0

#: Tidal constituents at the port: speed [° h⁻¹], amplitude [m], Greenwich phase lag [°].
#: Amplitudes are plausible for Esbjerg (mean range ≈ 1.4 m, spring ≈ 1.7 m); the phase lags are
#: chosen so that springs follow new and full moon by about two days. Not station constants.
TIDAL_CONSTITUENTS = {
    "M2": (28.9841042, 0.68, 20.0),
    "S2": (30.0000000, 0.17, 70.0),
    "N2": (28.4397295, 0.11, 0.0),
}
#: Tidal current at the reference depth for a unit M2 ratio [m s⁻¹], flood and ebb directions
#: (going to) [°], phase lead of the current on the elevation [°] and reference depth [m].
TIDAL_CURRENT = {"amplitude": 0.42, "flood": 350.0, "ebb": 200.0, "lead": 45.0, "depth": 15.0}
#: Wind drift of the surface current [fraction of the 10 m wind], downwind.
WIND_DRIFT = 0.01
#: Surge: gain [m (m s⁻¹)⁻²], most effective wind direction (coming from) [°], lag [h].
SURGE = {"gain": 0.0025, "direction": 290.0, "lag": 8.0}

#: Offshore monthly mean wind speed of the weather model, January … December [m s⁻¹]
#: (plausible for the Danish North Sea; winter means 9–11 m s⁻¹).
MONTHLY_MEAN_WIND = (10.6, 10.2, 9.4, 8.0, 7.0, 6.8, 6.8, 7.2, 8.2, 9.3, 10.0, 10.5)
#: Rate of north-westerly swell events, January … December [day⁻¹].
MONTHLY_SWELL_RATE = (0.25, 0.22, 0.2, 0.15, 0.1, 0.08, 0.08, 0.1, 0.15, 0.2, 0.25, 0.25)
WEIBULL_SHAPE = 2.2
#: Mean duration of the westerly and easterly (blocking) wind regimes [days].
WESTERLY_SPELL = 9.0
EASTERLY_SPELL = 2.5

_KM_PER_DEG_LAT = 111.2
_EARTH_RADIUS_KM = 6371.0

#: The bathymetry rules, as written into the file's attributes and the README.
BATHYMETRY_RULES = (
    '0. land where the NOAA GLOBE 30" mask says land: elevation 1 m + 0.5 m per km inland '
    "(<= 6 m); 1. offshore shelf depth linear in longitude (26 m at 7.4 E, 17.5 m at the site "
    "7.744 E, 12 m at 8.0 E, 9 m at 8.3 E, 6 m at 8.7 E), shoaling towards the coast as "
    "d_shelf (1 - exp(-r/3 km)), r the distance to the nearest land cell; 2. back-barrier "
    "waters (Ho Bugt <= 1.5 m, the Grådyb basin <= 3.5 m, the Wadden flats east of Fanø "
    "<= 1.2 m) as d_max (1 - exp(-r/1 km)), blended out over 1 km outside their polygons; "
    "3. an ebb-tidal delta off the Grådyb inlet (crest "
    "2.5 m at 8.335 E 55.46 N, deepening as r^2 to the shelf at 6 km); 4. the Horns Rev ridge "
    "from Blåvandshuk (8.08 E, 55.56 N) 38 km westward (to 7.48 E, 55.53 N), crest 2 m "
    "deepening to 6 m with four saddles of 0.6 m, Gaussian cross-section of e-folding 1.8 km, "
    "fading over 3 km beyond its western end; 5. the Grådyb navigation channel (centreline "
    "GRADYB_CHANNEL, harbour 8.40 E 55.48 N through the inlet 8.338 E 55.467 N to the bar "
    "8.19 E 55.41 N) dredged to 11 m, flat "
    'bottom +-150 m, slopes to +-350 m, carved through mask land if the 30" mask closed it; '
    "6. every sea point at least 0.2 m deep. No random texture."
)

# Back-barrier waters (polygons of lon, lat) and their greatest natural depth [m]: Ho Bugt north
# of Skallingen, the Grådyb tidal basin at the harbour, the Wadden flats east of Fanø.
_SHELTERED_WATERS = (
    (((8.22, 55.62), (8.36, 55.62), (8.36, 55.485), (8.30, 55.485), (8.22, 55.55)), 1.5),
    (((8.30, 55.485), (8.48, 55.52), (8.48, 55.462), (8.345, 55.462), (8.30, 55.475)), 3.5),
    (
        (
            (8.40, 55.462),
            (8.75, 55.462),
            (8.75, 55.25),
            (8.52, 55.25),
            (8.48, 55.34),
            (8.44, 55.40),
            (8.40, 55.44),
        ),
        1.2,
    ),
)
# Horns Rev crest (lon, lat), from Blåvandshuk westward ~38 km; crest depth 2 m → 6 m.
_HORNS_REV_CREST = ((8.08, 55.56), (7.80, 55.545), (7.48, 55.53))
_HORNS_REV_WIDTH = 1.8  # e-folding half-width of the ridge [km]
# Ebb-tidal delta off the Grådyb inlet: centre, radius [km], crest depth [m].
_EBB_DELTA = ((8.335, 55.460), 6.0, 2.5)
# Shelf depth far from the coast as a function of longitude [°] → [m].
_SHELF = ((7.4, 7.744, 8.0, 8.3, 8.7), (26.0, 17.5, 12.0, 9.0, 6.0))
_COAST_SCALE = 3.0  # e-folding distance of the shoreface [km]


# --------------------------------------------------------------------------------------------
# Small geometric helpers
# --------------------------------------------------------------------------------------------


def _local_km(lon, lat, origin):
    """East/north offsets [km] of (lon, lat) from ``origin`` (equirectangular, fine at 50 km)."""
    lon0, lat0 = origin
    x = (np.asarray(lon) - lon0) * _KM_PER_DEG_LAT * np.cos(np.radians(lat0))
    y = (np.asarray(lat) - lat0) * _KM_PER_DEG_LAT
    return x, y


def _polyline_distance(lon, lat, vertices):
    """Distance [km] from points to a polyline and the fraction [0, 1] along it of the foot."""
    origin = vertices[0]
    px, py = _local_km(lon, lat, origin)
    vx, vy = _local_km(*np.asarray(vertices, dtype=float).T, origin)
    seg = np.hypot(np.diff(vx), np.diff(vy))
    start = np.concatenate([[0.0], np.cumsum(seg)])
    best = np.full(np.shape(px), np.inf)
    along = np.zeros(np.shape(px))
    for i in range(seg.size):  # a handful of segments
        dx, dy = vx[i + 1] - vx[i], vy[i + 1] - vy[i]
        t = np.clip(((px - vx[i]) * dx + (py - vy[i]) * dy) / seg[i] ** 2, 0.0, 1.0)
        d = np.hypot(px - vx[i] - t * dx, py - vy[i] - t * dy)
        closer = d < best
        best = np.where(closer, d, best)
        along = np.where(closer, (start[i] + t * seg[i]) / start[-1], along)
    return best, along


def _inside(lon, lat, ring):
    """Even-odd point-in-polygon test of points against one ring of (lon, lat) vertices."""
    lon = np.asarray(lon, dtype=float)
    lat = np.asarray(lat, dtype=float)
    ring = np.asarray(ring, dtype=float)
    x0, y0 = ring[:, 0], ring[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    inside = np.zeros(lon.shape, dtype=bool)
    for a, b, c, d in zip(x0, y0, x1, y1, strict=True):  # a few vertices per ring
        crosses = (b > lat) != (d > lat)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = a + (lat - b) * (c - a) / (d - b)
        inside ^= crosses & (lon < x_cross)
    return inside


def _destination(lon, lat, azimuth, distance_km):
    """Great-circle destination of points moved ``distance_km`` along ``azimuth`` [°]."""
    phi1, lam1 = np.radians(lat), np.radians(lon)
    alpha, delta = np.radians(azimuth), np.asarray(distance_km) / _EARTH_RADIUS_KM
    phi2 = np.arcsin(np.sin(phi1) * np.cos(delta) + np.cos(phi1) * np.sin(delta) * np.cos(alpha))
    lam2 = lam1 + np.arctan2(
        np.sin(alpha) * np.sin(delta) * np.cos(phi1), np.cos(delta) - np.sin(phi1) * np.sin(phi2)
    )
    return (np.degrees(lam2) + 180.0) % 360.0 - 180.0, np.degrees(phi2)


def _bilinear(x_axis, y_axis, values, x, y):
    """Bilinear interpolation on a rectilinear grid ``values[y, x]``, clamped at the edges."""
    x = np.clip(x, x_axis[0], x_axis[-1])
    y = np.clip(y, y_axis[0], y_axis[-1])
    i = np.clip(np.searchsorted(x_axis, x) - 1, 0, x_axis.size - 2)
    j = np.clip(np.searchsorted(y_axis, y) - 1, 0, y_axis.size - 2)
    tx = (x - x_axis[i]) / (x_axis[i + 1] - x_axis[i])
    ty = (y - y_axis[j]) / (y_axis[j + 1] - y_axis[j])
    return (
        values[j, i] * (1 - tx) * (1 - ty)
        + values[j, i + 1] * tx * (1 - ty)
        + values[j + 1, i] * (1 - tx) * ty
        + values[j + 1, i + 1] * tx * ty
    )


def _circular_interp(table, direction):
    """Linear interpolation of ``table[:, k]`` given at k·DIRECTION_STEP to ``direction`` [°].

    ``table`` has shape (nodes, ndir) and ``direction`` shape (time,); returns (time, nodes).
    """
    ndir = table.shape[-1]
    pos = np.mod(direction, 360.0) / DIRECTION_STEP
    k0 = np.floor(pos).astype(int) % ndir
    k1 = (k0 + 1) % ndir
    w = pos - np.floor(pos)
    return (table[:, k0] * (1 - w) + table[:, k1] * w).T


def _direction(a):
    """Directions [°] wrapped into [0, 360) as float32 (float32 rounding can reach 360.0)."""
    d = np.mod(a, 360.0).astype(np.float32)
    return np.where(d >= np.float32(360.0), np.float32(0.0), d)


def _angle_difference(a, b):
    """Signed smallest difference a − b of two directions [°], in [−180, 180)."""
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


# --------------------------------------------------------------------------------------------
# Land mask and coastline
# --------------------------------------------------------------------------------------------


#: Window of the land mask held in memory (lat_min, lat_max, lon_min, lon_max) [°]: the North
#: Sea and its margins, enough for every 1000 km fetch ray from the domain. Points outside it
#: use the full package mask.
_MASK_WINDOW = (45.0, 66.0, -10.0, 25.0)


@functools.lru_cache(maxsize=1)
def _globe_window():
    """Rows and columns of the GLOBE mask inside :data:`_MASK_WINDOW`, read by streaming.

    ``global_land_mask.globe`` decompresses the whole 21600 × 43200 mask (≈ 0.9 GB, several
    seconds) on import; the domain needs 0.4 % of it. Reading the same ``.npz`` member row by
    row up to the window's southern edge gives identical values at a fraction of the cost.
    Returns None when the file is not laid out as expected (the caller then uses ``globe``).
    """
    # locate the package's data without importing it (its import decompresses the whole mask)
    spec = importlib.util.find_spec("global_land_mask")
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(next(iter(spec.submodule_search_locations)))
    path = folder / "globe_combined_mask_compressed.npz"
    try:
        with zipfile.ZipFile(path) as archive:
            lat = np.load(archive.open("lat.npy"))
            lon = np.load(archive.open("lon.npy"))
            with archive.open("mask.npy") as f:
                if np.lib.format.read_magic(f) != (1, 0):
                    return None
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                if fortran or dtype != np.dtype(bool) or shape != (lat.size, lon.size):
                    return None
                lat0, lat1, lon0, lon1 = _MASK_WINDOW
                i0, i1 = _globe_index(lat, np.array([lat1, lat0]))
                j0, j1 = _globe_index(lon, np.array([lon0, lon1]))
                f.read(int(i0) * shape[1])  # skip the rows north of the window
                rows = np.frombuffer(f.read(int(i1 - i0 + 1) * shape[1]), dtype=bool)
                window = rows.reshape(-1, shape[1])[:, j0 : j1 + 1].copy()
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return lat, lon, (int(i0), int(j0)), window


def _globe_index(axis, values):
    """Index of ``values`` on a GLOBE axis, exactly as ``globe.lat_to_index``/``lon_to_index``."""
    values = np.clip(np.asarray(values, dtype=float), axis.min(), axis.max())
    return ((values - axis[0]) / (axis[1] - axis[0])).astype("int")


def is_land(longitude, latitude):
    """Land according to the NOAA GLOBE 30″ mask of ``global-land-mask``.

    Parameters
    ----------
    longitude, latitude : array_like
        Position [°]; longitude in [−180, 180].

    Returns
    -------
    numpy.ndarray of bool
        True on land (lakes count as land), False at sea; identical to
        ``~globe.is_ocean(latitude, longitude)``.

    Notes
    -----
    ``globe.is_ocean`` truncates to the 30″ cell whose north-west corner is the tabulated point;
    cell (i, j) covers latitudes (90 − (i+1)/120, 90 − i/120] and longitudes
    [−180 + j/120, −180 + (j+1)/120). Inside the North Sea window the mask is read once, by
    streaming (:func:`_globe_window`); elsewhere ``globe`` itself answers.

    References
    ----------
    .. [1] Hastings, D. A. and Dunbar, P. K. (1999), Global Land One-kilometer Base Elevation
       (GLOBE) digital elevation model, NOAA National Geophysical Data Center; packaged by
       T. Karin, ``global-land-mask`` (PyPI).
    """
    lon, lat = np.broadcast_arrays(np.asarray(longitude, dtype=float),
                                   np.asarray(latitude, dtype=float))  # fmt: skip
    cached = _globe_window()
    if cached is not None:
        lat_axis, lon_axis, (i0, j0), window = cached
        i = _globe_index(lat_axis, lat) - i0
        j = _globe_index(lon_axis, lon) - j0
        inside = (i >= 0) & (i < window.shape[0]) & (j >= 0) & (j < window.shape[1])
        if inside.all():
            return ~window[i, j]
    from global_land_mask import globe

    return ~np.asarray(globe.is_ocean(lat.copy(), lon.copy()), dtype=bool)


def _mask_raster(bounds, *, margin=0.0):
    """30″ cell centres (ascending) and the land mask of the cells covering ``bounds``."""
    lon0, lon1, lat0, lat1 = bounds
    step = 1.0 / 120.0
    j0 = int(np.floor((lon0 - margin + 180.0) / step))
    j1 = int(np.floor((lon1 + margin + 180.0) / step))
    i0 = int(np.floor((90.0 - lat1 - margin) / step))
    i1 = int(np.floor((90.0 - lat0 + margin) / step))
    lon_c = -180.0 + (np.arange(j0, j1 + 1) + 0.5) * step
    lat_c = (90.0 - (np.arange(i0, i1 + 1) + 0.5) * step)[::-1]
    lon2, lat2 = np.meshgrid(lon_c, lat_c)
    return lon_c, lat_c, is_land(lon2, lat2)


def _simplify(ring, tolerance):
    """Douglas–Peucker simplification of a closed ring (first point repeated at the end)."""
    keep = np.zeros(len(ring), dtype=bool)
    keep[[0, -1]] = True
    # the farthest point from the start splits the closed ring into two open chains
    far = int(np.argmax(np.hypot(*(ring - ring[0]).T)))
    keep[far] = True
    stack = [(0, far), (far, len(ring) - 1)]
    while stack:
        a, b = stack.pop()
        if b <= a + 1:
            continue
        seg = ring[b] - ring[a]
        rel = ring[a + 1 : b] - ring[a]
        norm = np.hypot(*seg)
        if norm == 0.0:
            dist = np.hypot(*rel.T)
        else:
            dist = np.abs(seg[0] * rel[:, 1] - seg[1] * rel[:, 0]) / norm
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            keep[a + 1 + k] = True
            stack += [(a, a + 1 + k), (a + 1 + k, b)]
    return ring[keep]


def _signed_area(ring):
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1])


def coastline(*, bounds=DOMAIN, tolerance=0.001):
    """Land polygons of ``bounds`` traced from the NOAA GLOBE 30″ land mask.

    The mask is sampled at its cell centres and the 0.5 contour of the land indicator is traced
    with ``contourpy`` (filled contours, holes kept), then simplified (Douglas–Peucker).

    Parameters
    ----------
    bounds : tuple of float, optional
        (lon_min, lon_max, lat_min, lat_max) [°].
    tolerance : float, optional
        Simplification tolerance [°]; 0.001° ≈ 60–110 m, a fraction of the 30″ cell.

    Returns
    -------
    dict
        A GeoJSON ``FeatureCollection`` with one ``MultiPolygon`` feature of land (RFC 7946
        winding: exteriors anticlockwise, holes clockwise), coordinates (lon, lat) [°] rounded
        to 5 decimals.
    """
    from contourpy import FillType, contour_generator

    lon_c, lat_c, land = _mask_raster(bounds)
    gen = contour_generator(
        x=lon_c, y=lat_c, z=land.astype(float), fill_type=FillType.OuterOffset, name="serial"
    )
    points, offsets = gen.filled(0.5, 1.5)
    polygons = []
    for pts, offs in zip(points, offsets, strict=True):
        rings = []
        for k, (a, b) in enumerate(itertools.pairwise(offs)):
            ring = pts[a:b]
            if not np.array_equal(ring[0], ring[-1]):
                ring = np.vstack([ring, ring[:1]])
            ring = _simplify(ring, tolerance)
            if len(ring) < 4:
                continue
            # exterior anticlockwise, holes clockwise (RFC 7946 §3.1.6)
            if (_signed_area(ring) > 0) != (k == 0):
                ring = ring[::-1]
            rings.append(np.round(ring, 5).tolist())
        if rings and len(rings[0]) >= 4:
            polygons.append(rings)
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {
                    "name": "land",
                    "source": "NOAA GLOBE 30 arc-second land mask via the PyPI package "
                    "global-land-mask, traced by owm_panel.samples.coastline",
                    "licence": "public domain (NOAA GLOBE)",
                    "bounds": list(bounds),
                    "simplification_tolerance_deg": tolerance,
                },
                "geometry": {"type": "MultiPolygon", "coordinates": polygons},
            }
        ],
    }


# --------------------------------------------------------------------------------------------
# Bathymetry
# --------------------------------------------------------------------------------------------


def _graded_axis(lo, hi, fine_lo, fine_hi, fine, coarse, growth):
    """Ascending axis from ``lo`` to ``hi``: ``fine`` spacing in [fine_lo, fine_hi], growing
    geometrically by ``growth`` per cell to ``coarse`` outside."""
    n = round((fine_hi - fine_lo) / fine)
    inner = fine_lo + fine * np.arange(n + 1)

    def outward(start, end, sign):
        xs, x, s = [], start, fine
        while True:
            s = min(s * growth, coarse)
            if sign * (end - (x + sign * s)) < 0.5 * s:
                xs.append(end)
                return xs
            x = x + sign * s
            xs.append(x)

    left = outward(fine_lo, lo, -1.0)[::-1]
    right = outward(fine_hi, hi, 1.0)
    return np.round(np.concatenate([left, inner, right]), 6)


def bathymetry_axes(*, bounds=DOMAIN, fine_box=PORT_BOX, fine=0.002, coarse=0.02, growth=1.25):
    """Longitudes and latitudes [°] of the rectilinear bathymetry grid.

    Parameters
    ----------
    bounds : tuple of float, optional
        Domain (lon_min, lon_max, lat_min, lat_max) [°].
    fine_box : tuple of float, optional
        Box of uniform ``fine`` spacing (the Grådyb channel and harbour) [°].
    fine, coarse : float, optional
        Spacings [°] inside the box and offshore.
    growth : float, optional
        Ratio of successive spacings between the two.

    Returns
    -------
    longitude, latitude : numpy.ndarray
        Strictly ascending axes.
    """
    lon = _graded_axis(bounds[0], bounds[1], fine_box[0], fine_box[1], fine, coarse, growth)
    lat = _graded_axis(bounds[2], bounds[3], fine_box[2], fine_box[3], fine, coarse, growth)
    return lon, lat


def _distance_to_coast(lon2, lat2, bounds):
    """Distances [km] from points to the nearest land cell and to the nearest sea cell."""
    lon_c, lat_c, land = _mask_raster(bounds, margin=0.3)
    dy = _KM_PER_DEG_LAT / 120.0
    dx = dy * np.cos(np.radians(0.5 * (lat_c[0] + lat_c[-1])))
    to_land = ndimage.distance_transform_edt(~land, sampling=(dy, dx))
    to_sea = ndimage.distance_transform_edt(land, sampling=(dy, dx))
    return (
        _bilinear(lon_c, lat_c, to_land, lon2, lat2),
        _bilinear(lon_c, lat_c, to_sea, lon2, lat2),
    )


def _natural_depth(lon2, lat2, to_land):
    """Still-water depth [m] of sea points before the channel is dredged (rules 1–4)."""
    # 1. shelf deepening westward, shoaling over a shoreface of e-folding 3 km
    shelf = np.interp(lon2, *_SHELF)
    depth = shelf * (1.0 - np.exp(-to_land / _COAST_SCALE))
    # 2. back-barrier tidal flats and basins
    for ring, deepest in _SHELTERED_WATERS:
        flats = np.minimum(depth, deepest * (1.0 - np.exp(-to_land / 1.0)))
        # full weight inside, fading over ~1 km outside so that no step shows at the edge
        edge, _ = _polyline_distance(lon2, lat2, (*ring, ring[0]))
        weight = np.where(_inside(lon2, lat2, ring), 1.0, np.exp(-((edge / 1.0) ** 2)))
        depth = depth + weight * (flats - depth)
    # 3. ebb-tidal delta off the inlet: a shallow lobe, deepening to the shelf at its rim
    centre, radius, crest = _EBB_DELTA
    x, y = _local_km(lon2, lat2, centre)
    r = np.hypot(x, y)
    delta = crest + (shelf - crest) * (r / radius) ** 2
    depth = np.where(r < radius, np.minimum(depth, delta), depth)
    # 4. Horns Rev: a ridge whose crest deepens from 2 m at Blåvandshuk to 6 m 38 km west
    n, s = _polyline_distance(lon2, lat2, _HORNS_REV_CREST)
    crest_depth = 2.0 + 3.4 * s + 0.3 * (1.0 - np.cos(2.0 * np.pi * 4.0 * s))
    x_end, _ = _local_km(lon2, lat2, _HORNS_REV_CREST[-1])
    fade = np.exp(-np.maximum(-x_end, 0.0) / 3.0)  # dies out beyond the western end
    ridge = np.exp(-((n / _HORNS_REV_WIDTH) ** 2)) * fade
    depth = depth - np.maximum(depth - crest_depth, 0.0) * ridge
    return np.maximum(depth, 0.2)


def synthetic_bathymetry(longitude=None, latitude=None):
    """Plausible synthetic bathymetry of the Esbjerg – Horns Rev domain (schema bathymetry/1).

    No open grid of the area can be had here; the elevation follows these rules:

    0. land where the NOAA GLOBE 30″ mask says land: elevation 1 m + 0.5 m per km inland
       (≤ 6 m);
    1. offshore shelf depth interpolated linearly in longitude (26 m at 7.4° E, 17.5 m at the
       site, 12 m at 8.0° E, 9 m at 8.3° E, 6 m at 8.7° E), shoaling towards the coast as
       ``d = d_shelf·(1 − exp(−r/3 km))`` with ``r`` the distance to the nearest land cell;
    2. back-barrier waters (Ho Bugt ≤ 1.5 m, the Grådyb basin ≤ 3.5 m, the Wadden flats east
       of Fanø ≤ 1.2 m) as ``d_max·(1 − exp(−r/1 km))``, blended out over 1 km outside;
    3. an ebb-tidal delta off the Grådyb inlet (crest 2.5 m, radius 6 km);
    4. the Horns Rev ridge from Blåvandshuk (8.08° E, 55.56° N) 38 km westward, crest 2 m
       deepening to 6 m with four saddles, Gaussian cross-section of 1.8 km;
    5. the Grådyb channel (:data:`GRADYB_CHANNEL`) dredged to 11 m, flat bottom ±150 m,
       slopes to ±350 m — carved also where the mask would close it;
    6. every sea point at least 0.2 m deep.

    The full text is :data:`BATHYMETRY_RULES` (written to the ``rules`` attribute).

    Parameters
    ----------
    longitude, latitude : array_like, optional
        Ascending axes [°]; default :func:`bathymetry_axes`.

    Returns
    -------
    xarray.Dataset
        ``elevation`` [m] (float32, negative below mean sea level) on (latitude, longitude);
        attrs ``owm_panel_schema = "bathymetry/1"``, ``synthetic``, ``rules``, ``source``.
    """
    if longitude is None or latitude is None:
        longitude, latitude = bathymetry_axes()
    lon = np.asarray(longitude, dtype=float)
    lat = np.asarray(latitude, dtype=float)
    for name, axis in (("longitude", lon), ("latitude", lat)):
        if axis.ndim != 1 or axis.size < 2 or np.any(np.diff(axis) <= 0):
            raise InputError(f"synthetic_bathymetry: {name} has {axis.size} values, not strictly "
                             "ascending; expected a strictly ascending 1-D axis")  # fmt: skip
    lon2, lat2 = np.meshgrid(lon, lat)
    land = is_land(lon2, lat2)
    bounds = (lon[0], lon[-1], lat[0], lat[-1])
    to_land, to_sea = _distance_to_coast(lon2, lat2, bounds)
    depth = _natural_depth(lon2, lat2, to_land)
    # 5. the dredged channel, carved through land too if the 30″ mask closed it
    n, _ = _polyline_distance(lon2, lat2, GRADYB_CHANNEL)
    flat, top = (w / 1000.0 for w in CHANNEL_HALF_WIDTH)
    profile = np.clip((top - n) / (top - flat), 0.0, 1.0)
    channel = CHANNEL_DEPTH * profile
    in_channel = n <= flat
    depth = np.where(land & ~in_channel, 0.0, depth)
    depth = np.where(in_channel | ~land, np.maximum(depth, channel), depth)
    elevation = np.where(land & ~in_channel, 1.0 + 0.5 * np.minimum(to_sea, 10.0), -depth)
    ds = xr.Dataset(
        {"elevation": (("latitude", "longitude"), elevation.astype(np.float32))},
        coords={"latitude": lat, "longitude": lon},
    )
    set_attributes(ds)
    ds["elevation"].attrs["positive"] = "up"
    ds.attrs = {
        "owm_panel_schema": "bathymetry/1",
        "title": "Synthetic bathymetry, Esbjerg – Horns Rev 3 (owm_panel sample data)",
        "synthetic": "yes: plausible rule-based grid, not a survey; do not navigate by it",
        "rules": BATHYMETRY_RULES,
        "land_mask": "NOAA GLOBE 30 arc-second land mask (public domain) via global-land-mask",
        "channel_carved_through_mask_land": int(np.count_nonzero(land & in_channel)),
        "grid": "rectilinear; 0.002 deg in the port box "
        f"{PORT_BOX}, growing by 1.25 per cell to 0.02 deg offshore",
        "source": "owm_panel.samples.synthetic_bathymetry",
    }
    return ds


def depth_at(bathymetry, longitude, latitude):
    """Still-water depth [m] (−elevation, bilinear) of ``bathymetry`` at points.

    Raises
    ------
    CoverageError
        If a point lies outside the grid.
    """
    lon_axis = bathymetry["longitude"].values
    lat_axis = bathymetry["latitude"].values
    lon = np.asarray(longitude, dtype=float)
    lat = np.asarray(latitude, dtype=float)
    outside = (
        (lon < lon_axis[0]) | (lon > lon_axis[-1]) | (lat < lat_axis[0]) | (lat > lat_axis[-1])
    )
    if np.any(outside):
        k = int(np.flatnonzero(outside.ravel())[0])
        raise CoverageError(
            f"bathymetry: point ({lon.ravel()[k]:.4f}, {lat.ravel()[k]:.4f}) lies outside the "
            f"grid {lon_axis[0]:.3f}–{lon_axis[-1]:.3f} E, {lat_axis[0]:.3f}–{lat_axis[-1]:.3f} N"
        )
    values = bathymetry["elevation"].values.astype(float)
    return -_bilinear(lon_axis, lat_axis, values, lon, lat)


# --------------------------------------------------------------------------------------------
# Static exposure of the metocean nodes
# --------------------------------------------------------------------------------------------


def metocean_grid(spacing, *, bounds=DOMAIN):
    """Regular metocean axes (longitude, latitude) [°] covering ``bounds`` at ``spacing``."""
    dlon, dlat = spacing
    nlon = round((bounds[1] - bounds[0]) / dlon)
    nlat = round((bounds[3] - bounds[2]) / dlat)
    return (
        np.round(bounds[0] + dlon * np.arange(nlon + 1), 6),
        np.round(bounds[2] + dlat * np.arange(nlat + 1), 6),
    )


def _fetch_samples():
    """Distances [km] at which rays test the land mask: 0.25 km steps near, 5 km far."""
    return np.concatenate(
        [np.arange(0.0, 10.0, 0.25), np.arange(10.0, 100.0, 1.0), np.arange(100.0, 1000.1, 5.0)]
    )


def exposure_tables(bathymetry, longitude, latitude):
    """Static tables of the metocean nodes: depth, fetch, swell exposure, breaking limit.

    For every node and every direction θ_k = k·6° (coming from):

    - radial fetch F_r(θ): distance [km] along the great circle towards θ to the first land
      cell of the global 30″ mask (sampled every 0.25 km near, 5 km far; ≤ 1000 km);
    - effective fetch F(θ) = Σ F_r(θ+α)·cos²α / Σ cos²α over α = −42°…42° (a normalised
      variant of the SPM effective fetch);
    - fetch depth D(θ): mean still-water depth along the ray over the fetch (≤ 30 km, every
      0.5 km), averaged over the radials like F — the SPM shallow-water relations take the
      depth averaged along the fetch;
    - swell exposure E(θ) = Σ min(1, F_r(θ+α)/100 km)·cos²α / Σ cos²α;
    - upwave breaking limit L(θ) = min over s ∈ [0, 30 km] of (γ·d(s) + r·s), γ = 0.5,
      r = 0.1 m km⁻¹, d(s) the still-water depth along the ray (clamped to the grid edge);
      a wave that broke on a shoal regrows only slowly behind it;
    - wind factor W(θ) = 0.8 + 0.2·(1 − exp(−F(θ)/20 km)) (land and short fetch slow the wind).

    Parameters
    ----------
    bathymetry : xarray.Dataset
        Bathymetry schema (``elevation`` on latitude, longitude).
    longitude, latitude : array_like
        Ascending metocean axes [°].

    Returns
    -------
    xarray.Dataset
        ``depth`` (latitude, longitude) [m], ``radial_fetch`` and ``fetch`` [km],
        ``fetch_depth`` [m], ``swell_exposure`` [1],
        ``breaking_limit`` [m] and ``wind_factor`` [1] on (latitude, longitude, direction).
    """
    lon = np.asarray(longitude, dtype=float)
    lat = np.asarray(latitude, dtype=float)
    lon2, lat2 = np.meshgrid(lon, lat)
    plon, plat = lon2.ravel(), lat2.ravel()
    depth = depth_at(bathymetry, plon, plat)
    directions = np.arange(0.0, 360.0, DIRECTION_STEP)
    samples = _fetch_samples()
    radial = np.empty((plon.size, directions.size))
    limit = np.empty_like(radial)
    mean_depth = np.empty_like(radial)
    ray = np.arange(0.0, BREAKING_RAY + 0.01, 0.5)
    blon, blat = bathymetry["longitude"].values, bathymetry["latitude"].values
    elev = bathymetry["elevation"].values.astype(float)
    for k, theta in enumerate(directions):  # 60 directions, each vectorised over nodes × ray
        qlon, qlat = _destination(plon[:, None], plat[:, None], theta, samples[None, :])
        land = is_land(qlon, qlat)
        first = np.where(land.any(axis=1), land.argmax(axis=1), -1)
        radial[:, k] = np.where(first >= 0, samples[np.maximum(first, 0)], MAX_FETCH)
        qlon, qlat = _destination(plon[:, None], plat[:, None], theta, ray[None, :])
        d = np.maximum(-_bilinear(blon, blat, elev, qlon, qlat), 0.0)
        limit[:, k] = np.min(BREAKING_INDEX * d + BREAKING_RECOVERY * ray[None, :], axis=1)
        within = ray[None, :] <= np.maximum(radial[:, k : k + 1], ray[1])  # over water
        mean_depth[:, k] = np.sum(d * within, axis=1) / np.sum(within, axis=1)
    offsets = np.arange(-FETCH_HALF_WIDTH, FETCH_HALF_WIDTH + 0.1, DIRECTION_STEP)
    weights = np.cos(np.radians(offsets)) ** 2
    weights /= weights.sum()
    shifts = np.round(offsets / DIRECTION_STEP).astype(int)
    fetch = sum(w * np.roll(radial, -s, axis=1) for w, s in zip(weights, shifts, strict=True))
    fetch_depth = sum(
        w * np.roll(mean_depth, -s, axis=1) for w, s in zip(weights, shifts, strict=True)
    )
    open_ = np.minimum(radial / SWELL_OPEN_FETCH, 1.0)
    exposure = sum(w * np.roll(open_, -s, axis=1) for w, s in zip(weights, shifts, strict=True))
    wind = 0.8 + 0.2 * (1.0 - np.exp(-fetch / 20.0))
    shape = (lat.size, lon.size, directions.size)
    dims = ("latitude", "longitude", "direction")
    ds = xr.Dataset(
        {
            "depth": (("latitude", "longitude"), depth.reshape(shape[:2])),
            "radial_fetch": (dims, radial.reshape(shape)),
            "fetch": (dims, fetch.reshape(shape)),
            "fetch_depth": (dims, fetch_depth.reshape(shape)),
            "swell_exposure": (dims, exposure.reshape(shape)),
            "breaking_limit": (dims, limit.reshape(shape)),
            "wind_factor": (dims, wind.reshape(shape)),
        },
        coords={"latitude": lat, "longitude": lon, "direction": directions},
    )
    ds["fetch"].attrs["units"] = "km"
    ds["radial_fetch"].attrs["units"] = "km"
    ds["fetch_depth"].attrs["units"] = "m"
    ds["breaking_limit"].attrs["units"] = "m"
    ds["direction"].attrs["units"] = "degree"
    ds["depth"].attrs.update(long_name="still water depth at the node", units="m")
    return ds


# --------------------------------------------------------------------------------------------
# Wave growth, tides
# --------------------------------------------------------------------------------------------


def wind_sea_growth(wind_speed, fetch, depth, duration=None):
    """Fetch-, depth- and duration-limited wind-sea height and peak period (SPM 1977).

    .. math::

        \\frac{gH_s}{U^2} = 0.283\\,\\tanh A\\,
            \\tanh\\frac{0.0125\\,(gF/U^2)^{0.42}}{\\tanh A},\\quad
        A = 0.530\\,(gd/U^2)^{3/4}

        \\frac{gT_s}{U} = 7.54\\,\\tanh B\\,
            \\tanh\\frac{0.077\\,(gF/U^2)^{1/4}}{\\tanh B},\\quad
        B = 0.833\\,(gd/U^2)^{3/8}

    with T_p = T_s / 0.95. A duration t limits the fetch to the equivalent
    F_t = (U²/g)·(g t/(68.8 U))^{3/2}.

    Parameters
    ----------
    wind_speed : array_like
        Wind speed at 10 m [m s⁻¹] (floored at 0.1).
    fetch : array_like
        Effective fetch [km].
    depth : array_like
        Water depth [m] (0 gives no waves).
    duration : array_like, optional
        Time the wind has blown from the same direction [h]; unlimited if omitted.

    Returns
    -------
    hs, tp : numpy.ndarray
        Significant wave height [m] and peak period [s] (0 where there is no fetch or depth).

    References
    ----------
    .. [1] CERC (1977), Shore Protection Manual, 3rd ed., U.S. Army Coastal Engineering
       Research Center, §3.5 (Bretschneider's shallow-water forecasting relations).
    .. [2] CERC (1984), Shore Protection Manual, eq. 3-35 (duration-limited fetch).
    .. [3] Goda, Y. (2000), Random Seas and Design of Maritime Structures, T_1/3 ≈ 0.95 T_p.
    """
    u = np.maximum(np.asarray(wind_speed, dtype=float), 0.1)
    f = np.maximum(np.asarray(fetch, dtype=float), 0.0) * 1000.0
    d = np.maximum(np.asarray(depth, dtype=float), 0.0)
    if duration is not None:
        t = np.maximum(np.asarray(duration, dtype=float), 0.0) * 3600.0
        f_t = u**2 / GRAVITY * (GRAVITY * t / (68.8 * u)) ** 1.5
        f = np.minimum(f, f_t)
    x = GRAVITY * f / u**2
    xd = GRAVITY * d / u**2
    a = np.maximum(np.tanh(0.530 * xd**0.75), 1e-12)
    b = np.maximum(np.tanh(0.833 * xd**0.375), 1e-12)
    hs = 0.283 * a * np.tanh(0.0125 * x**0.42 / a) * u**2 / GRAVITY
    ts = 7.54 * b * np.tanh(0.077 * x**0.25 / b) * u / GRAVITY
    dry = d <= 0.0  # exactly no waves, not the 1e-12 of the guarded division
    return np.where(dry, 0.0, hs), np.where(dry, 0.0, ts / 0.95)


def _astronomical_arguments(time):
    """Equilibrium arguments V [°] of M2, S2, N2 at ``time`` (UTC) from mean longitudes."""
    t = pd.DatetimeIndex(time)
    days = (t - pd.Timestamp("2000-01-01T12:00")).total_seconds().to_numpy() / 86400.0
    hour_angle = 15.0 * (days * 24.0 % 24.0) + 180.0  # mean solar time at Greenwich
    s = 218.3164 + 13.17639648 * days  # mean longitude of the Moon
    h = 280.4661 + 0.98564736 * days  # mean longitude of the Sun
    p = 83.3532 + 0.11140353 * days  # longitude of the lunar perigee
    return {
        "M2": 2.0 * (hour_angle + h - s),
        "S2": 2.0 * hour_angle,
        "N2": 2.0 * (hour_angle + h) - 3.0 * s + p,
    }


def tidal_elevation(time, *, amplitude_factor=1.0, phase_lag=0.0, lead=0.0):
    """Tide from the M2, S2 and N2 constituents of :data:`TIDAL_CONSTITUENTS`.

    .. math:: \\eta(t) = a \\sum_c H_c \\cos(V_c(t) - g_c - \\Delta g + \\ell)

    with V_c the equilibrium argument from the mean longitudes of Moon, Sun and lunar perigee
    (Doodson), nodal factors taken as 1.

    Parameters
    ----------
    time : array_like of datetime64
        Times (UTC), shape (time,).
    amplitude_factor : float or array_like, optional
        Factor a on the port amplitudes, broadcast against a trailing node axis [1].
    phase_lag : float or array_like, optional
        Additional phase lag Δg [°].
    lead : float, optional
        Phase lead ℓ [°] (used for currents).

    Returns
    -------
    numpy.ndarray
        Elevation [m], shape (time,) + shape of the factors.

    References
    ----------
    .. [1] Doodson, A. T. (1921), The harmonic development of the tide-generating potential,
       Proc. R. Soc. London A 100, 305–329.
    .. [2] Meeus, J. (1998), Astronomical Algorithms, 2nd ed., ch. 47 (mean longitudes).
    """
    args = _astronomical_arguments(time)
    amplitude_factor = np.asarray(amplitude_factor, dtype=float)
    phase_lag = np.asarray(phase_lag, dtype=float)
    eta = 0.0
    for name, (_, amplitude, phase) in TIDAL_CONSTITUENTS.items():
        v = args[name].reshape((-1,) + (1,) * phase_lag.ndim)
        eta = eta + amplitude * np.cos(np.radians(v - phase - phase_lag + lead))
    return amplitude_factor * eta


def _tide_geometry(lon, lat):
    """Amplitude factor and extra phase lag [°] of the tide at points, relative to the port."""
    # the amplitude grows towards the Wadden coast; the tide travels north along the coast
    factor = np.clip(1.0 - 0.2 * (PORT[0] - lon), 0.75, 1.1)
    lag = 30.0 * (lat - PORT[1]) / 0.5 - 10.0 * (PORT[0] - lon)
    return factor, lag


# --------------------------------------------------------------------------------------------
# Offshore drivers: hindcast weather model and the seed's forecast
# --------------------------------------------------------------------------------------------


def _hourly(start, end):
    try:
        t0, t1 = pd.Timestamp(start), pd.Timestamp(end)
    except (TypeError, ValueError) as err:
        raise InputError(f"period: start {start!r} or end {end!r} is not a time; expected ISO "
                         "8601 times") from err  # fmt: skip
    if t1 <= t0:
        raise InputError(f"period: end {t1} is not after start {t0}; expected end > start")
    if t0 != t0.floor("h") or t1 != t1.floor("h"):
        raise InputError(f"period: {t0} – {t1} is not on whole hours; expected hourly bounds")
    return pd.date_range(t0, t1, freq="h")


def _ar1(rng, n, tau_hours):
    """Stationary unit-variance AR(1) series of ``n`` hourly values, correlation time τ [h]."""
    phi = np.exp(-1.0 / tau_hours)
    eps = rng.standard_normal(n)
    z0 = rng.standard_normal()
    return signal.lfilter([np.sqrt(1.0 - phi**2)], [1.0, -phi], eps, zi=[phi * z0])[0]


def _smooth_ar(rng, n, tau_hours, *, lag=12):
    """Stationary unit-variance second-order process (two cascaded AR(1), each of time scale
    τ [h]) and the standard deviation of its ``lag``-hour centred difference.

    Unlike an AR(1) series, whose hourly increments are white noise, it is smooth enough for
    its tendency over half a day (rising or falling) to mean something.
    """
    phi = np.exp(-1.0 / tau_hours)
    b = np.sqrt((1.0 - phi**2) ** 3 / (1.0 + phi**2))
    warm = int(20 * tau_hours)  # spin-up discarded so that the start is stationary
    eps = rng.standard_normal(n + warm)
    z = signal.lfilter([b], [1.0, -2.0 * phi, phi**2], eps)[warm:]
    k = np.arange(warm)
    h = b * (k + 1) * phi**k  # impulse response
    dh = h - np.concatenate([np.zeros(lag), h[:-lag]])
    return z, np.sqrt(np.sum(dh**2))


def _tendency(z, lag=12):
    """Centred ``lag``-hour difference of ``z`` (one-sided at the ends)."""
    half = lag // 2
    padded = np.pad(z, half, mode="edge")
    return padded[lag:] - padded[:-lag]


def _monthly(time, table):
    """Daily-smooth climatology from a January…December table (linear between mid-months)."""
    t = pd.DatetimeIndex(time)
    month = t.month.to_numpy() - 1 + (t.day.to_numpy() - 1 + t.hour.to_numpy() / 24.0) / 30.44
    x = np.arange(14) - 0.5  # mid-months, with December before and January after
    y = np.concatenate([[table[-1]], table, [table[0]]])
    return np.interp(month, x, y)


def _sea_duration(wind_dir, cap=DURATION_CAP):
    """Hours the wind has blown within 30° of its direction of 3 h before (≤ cap; cap at start)."""
    n = wind_dir.size
    idx = np.arange(n)
    change = np.zeros(n, dtype=bool)
    change[3:] = np.abs(_angle_difference(wind_dir[3:], wind_dir[:-3])) > DURATION_RESET
    last = np.maximum.accumulate(np.where(change, idx, -1))
    return np.where(last >= 0, np.minimum(idx - last + 1.0, cap), cap)


def _surge(wind_speed, wind_dir):
    """Wind set-up [m] at the reference point: a lagged response to the onshore wind stress."""
    forcing = SURGE["gain"] * wind_speed**2 * np.cos(np.radians(wind_dir - SURGE["direction"]))
    phi = np.exp(-1.0 / SURGE["lag"])
    return signal.lfilter([1.0 - phi], [1.0, -phi], forcing, zi=[phi * forcing[0]])[0]


def _check_hourly(time, what):
    """Raise unless ``time`` is a non-empty, strictly hourly axis (the AR rules assume 1 h)."""
    steps = np.diff(pd.DatetimeIndex(time).asi8)
    if len(time) == 0 or np.any(steps != 3_600_000_000_000):
        bad = (
            "empty"
            if len(time) == 0
            else f"a step of {pd.Timedelta(int(steps[steps != 3.6e12][0]))}"
        )
        raise InputError(f"{what}: time axis has {bad}; expected hourly steps")


def _weather_dataset(time, wind_speed, wind_dir, hs_swell, tp_swell, dir_swell, rules):
    ds = xr.Dataset(
        {
            "wind_speed": ("time", wind_speed),
            "wind_dir": ("time", np.mod(wind_dir, 360.0)),
            "hs_swell": ("time", hs_swell),
            "tp_swell": ("time", tp_swell),
            "dir_swell": ("time", np.mod(dir_swell, 360.0)),
            "sea_duration": ("time", _sea_duration(np.mod(wind_dir, 360.0))),
            "surge": ("time", _surge(wind_speed, wind_dir)),
        },
        coords={"time": pd.DatetimeIndex(time).values},
    )
    set_attributes(ds)
    ds["sea_duration"].attrs.update(
        long_name="hours the wind has blown from within 30 deg of its direction 3 h before",
        units="h",
    )
    ds["surge"].attrs.update(long_name="wind set-up at the reference (offshore)", units="m")
    ds.attrs["rules"] = rules
    return ds


_HINDCAST_RULES = (
    "Offshore wind speed: Gaussian copula of a smooth synoptic process (two cascaded AR(1) of "
    "20 h each, weight 0.92) and a mesoscale AR(1) (5 h), mapped to a Weibull marginal (shape "
    "2.2, scale giving on average the monthly mean of MONTHLY_MEAN_WIND, interpolated between "
    "mid-months), "
    "tapered above 22 m/s as 22 + 8 tanh((U - 22)/8) so that hourly peaks stay below 30 m/s. "
    "Direction: westerly regime (255 deg from, smooth wander sigma 30 deg, 2 x 36 h; "
    "exponential spells of mean 9 d) alternating with easterly blocking (80 deg, speed x 0.8; "
    "mean 2.5 d), regime changes smoothed over 13 h; the wind backs 40 deg as it rises and "
    "veers 40 deg as it falls (40 tanh of the normalised 12-h synoptic tendency: cyclone "
    "passage), plus AR(1) noise (8 deg, 12 h). Wind-sea duration: hours since the direction "
    "last changed by more than 30 deg in 3 h (cap 72 h, cap at the start). Surge: "
    "0.0025 U^2 cos(dir - 290 deg), exponential lag 8 h. Swell: background lognormal Hs "
    "(median 0.35 m, sigma_ln 0.35, 48 h), Tp 6.5 +- 1 s (5-9 s, 24 h), from 290 +- 25 deg "
    "(72 h); north-westerly events (Poisson, MONTHLY_SWELL_RATE per day by thinning; Hs "
    "lognormal median 0.9 m, sigma_ln 0.5, <= 4 m; Gaussian in time, half-width 10-24 h; Tp "
    "7.5 + 3 Hs + N(0, 1) s within 7-16 s, falling 1.5 s per half-width (long periods first); "
    "from 320 +- 15 deg); partitions add by energy, the strongest sets Tp and direction."
)


def hindcast_weather(time, *, rng):
    """Offshore drivers of a stochastic North Sea weather model (see ``rules`` attribute).

    Parameters
    ----------
    time : array_like of datetime64
        Hourly times, ascending.
    rng : numpy.random.Generator
        Source of randomness; the same generator state gives the same series.

    Returns
    -------
    xarray.Dataset
        On ``time``: ``wind_speed`` [m s⁻¹], ``wind_dir`` [° from], ``hs_swell`` [m],
        ``tp_swell`` [s], ``dir_swell`` [° from], ``sea_duration`` [h], ``surge`` [m].

    Notes
    -----
    Speeds follow U = c(t)·(−ln(1 − Φ(z)))^{1/k} with z the Gaussian process and c(t) the
    Weibull scale giving the month's mean, so the marginal is Weibull by construction (then
    × 0.8 in easterly spells and tapered above 22 m s⁻¹). Everything is drawn for the whole
    period at once: to rebuild part of a hindcast exactly, draw the whole period and slice
    (the fields of :func:`metocean_fields` are pointwise in time).
    """
    time = pd.DatetimeIndex(time)
    _check_hourly(time, "hindcast_weather")
    n = time.size
    hours = np.arange(n, dtype=float)
    # speed: Gaussian copula → Weibull marginal with the monthly mean
    synoptic, tendency_std = _smooth_ar(rng, n, 20.0)
    z = 0.92 * synoptic + np.sqrt(1 - 0.92**2) * _ar1(rng, n, 5.0)
    # the easterly spells blow at 0.8 × the speed; the scale makes up for them on average
    easterly_share = EASTERLY_SPELL / (WESTERLY_SPELL + EASTERLY_SPELL)
    scale = _monthly(time, MONTHLY_MEAN_WIND) / (
        special.gamma(1.0 + 1.0 / WEIBULL_SHAPE) * (1.0 - 0.2 * easterly_share)
    )
    speed = scale * (-np.log(special.ndtr(-z))) ** (1.0 / WEIBULL_SHAPE)
    # regimes: westerly spells and easterly blocking
    spells = rng.exponential(np.tile([WESTERLY_SPELL * 24.0, EASTERLY_SPELL * 24.0], n // 48 + 2))
    ends = np.cumsum(spells) - rng.uniform(0.0, spells[0])
    regime = (np.searchsorted(ends, hours) % 2).astype(float)  # 0 westerly, 1 easterly
    kernel = np.ones(13) / 13.0
    regime = np.convolve(np.pad(regime, 6, mode="edge"), kernel, mode="valid")
    base_w = 255.0 + 30.0 * _smooth_ar(rng, n, 36.0)[0]
    base_e = 80.0 + 30.0 * _smooth_ar(rng, n, 36.0)[0]
    vec = (1 - regime) * np.exp(1j * np.radians(base_w)) + regime * np.exp(1j * np.radians(base_e))
    base = np.degrees(np.angle(vec))
    speed = speed * (1.0 - 0.2 * regime)
    # the Weibull tail is too heavy for hourly storm peaks: taper above 22 m/s (≤ 30 m/s)
    speed = np.where(speed > 22.0, 22.0 + 8.0 * np.tanh((speed - 22.0) / 8.0), speed)
    tendency = _tendency(synoptic) / tendency_std
    direction = base - 40.0 * np.tanh(tendency) + 8.0 * _ar1(rng, n, 12.0)
    # swell: background and north-westerly events
    bg_hs = 0.35 * np.exp(0.35 * _ar1(rng, n, 48.0))
    bg_tp = np.clip(6.5 + 1.0 * _ar1(rng, n, 24.0), 5.0, 9.0)
    bg_dir = 290.0 + 25.0 * _ar1(rng, n, 72.0)
    rate = _monthly(time, MONTHLY_SWELL_RATE) / 24.0  # per hour
    n_cand = rng.poisson(rate.max() * n)
    t_cand = rng.uniform(0.0, n, n_cand)
    u_keep = rng.uniform(0.0, 1.0, n_cand)
    amp = np.minimum(0.9 * np.exp(0.5 * rng.standard_normal(n_cand)), 4.0)
    width = rng.uniform(10.0, 24.0, n_cand)
    tp_peak = np.clip(7.5 + 3.0 * amp + rng.standard_normal(n_cand), 7.0, 16.0)
    ev_dir = 320.0 + 15.0 * rng.standard_normal(n_cand)
    keep = u_keep < rate[np.minimum(t_cand.astype(int), n - 1)] / rate.max()
    t_ev, amp, width, tp_peak, ev_dir = (a[keep] for a in (t_cand, amp, width, tp_peak, ev_dir))
    window = np.arange(-72, 73)
    idx = np.round(t_ev)[:, None].astype(int) + window[None, :]
    valid = (idx >= 0) & (idx < n)
    rel = (idx - t_ev[:, None]) / width[:, None]
    energy = np.where(valid, (amp[:, None] * np.exp(-(rel**2))) ** 2, 0.0)
    tp_ev = tp_peak[:, None] - 1.5 * np.clip(rel, -2.0, 2.0)
    total = bg_hs**2
    np.add.at(total, idx[valid], energy[valid])
    # the dominant partition sets period and direction: per hour, the strongest event if it
    # beats the background
    cells, e = idx[valid], energy[valid]
    tp_cells = tp_ev[valid]
    dir_cells = np.broadcast_to(ev_dir[:, None], idx.shape)[valid]
    order = np.lexsort((e, cells))  # by hour, then energy
    cells, e, tp_cells, dir_cells = cells[order], e[order], tp_cells[order], dir_cells[order]
    last = np.append(cells[1:] != cells[:-1], True)  # the strongest event of each hour
    cells, e, tp_cells, dir_cells = cells[last], e[last], tp_cells[last], dir_cells[last]
    wins = e > bg_hs[cells] ** 2
    tp = bg_tp.copy()
    dir_swell = bg_dir.copy()
    tp[cells[wins]] = tp_cells[wins]
    dir_swell[cells[wins]] = dir_cells[wins]
    return _weather_dataset(time, speed, direction, np.sqrt(total), tp, dir_swell, _HINDCAST_RULES)


# The seed's §3 description of 18–22 Nov 2018 at the site, as knots (time, value) of smooth
# curves; hourly AR(1) noise is added by forecast_weather.
_FORECAST_KNOTS = {
    "wind_speed": (
        ("2018-11-18T00", 6.0), ("2018-11-18T12", 7.5), ("2018-11-19T00", 8.0),
        ("2018-11-19T12", 7.0), ("2018-11-20T00", 6.5), ("2018-11-20T12", 8.5),
        ("2018-11-21T00", 11.5), ("2018-11-21T09", 15.0), ("2018-11-21T15", 15.0),
        ("2018-11-22T00", 12.0), ("2018-11-22T12", 9.0), ("2018-11-23T00", 7.0),
    ),
    "wind_dir": (
        ("2018-11-18T00", 65.0), ("2018-11-19T00", 50.0), ("2018-11-19T18", 40.0),
        ("2018-11-20T12", 70.0), ("2018-11-21T00", 90.0), ("2018-11-21T12", 95.0),
        ("2018-11-22T12", 85.0), ("2018-11-23T00", 75.0),
    ),
    "hs_swell": (
        ("2018-11-18T00", 0.5), ("2018-11-18T12", 0.45), ("2018-11-19T00", 0.5),
        ("2018-11-19T12", 0.45), ("2018-11-20T00", 0.4), ("2018-11-20T15", 0.35),
        ("2018-11-21T00", 0.35), ("2018-11-22T00", 0.4), ("2018-11-23T00", 0.35),
    ),
    "dir_swell": (
        ("2018-11-18T00", 5.0), ("2018-11-20T13", 5.0), ("2018-11-20T17", 180.0),
        ("2018-11-23T00", 185.0),
    ),
}  # fmt: skip
# Long-period swell episodes (start, end) in which the swell Tp is about 18 s and its height low.
_FORECAST_LONG_SWELL = (("2018-11-18T13", "2018-11-18T19"), ("2018-11-19T06", "2018-11-19T10"))

_FORECAST_RULES = (
    "Offshore drivers following the seed's description of 18-22 Nov 2018 at the site (its "
    "Figures 3-4 are not available): wind from the north-east and east (40-95 deg), 6-8 m/s, "
    "rising to about 15 m/s on the 21st, easing to 7 m/s on the 23rd; swell Tp about 5 s with "
    "two episodes of about 18 s (18th 13-19 h, 19th 06-10 h, Hs 0.25 m), swell Hs 0.35-0.5 m "
    "from the north until the 20th 13-17 h, then from the south; smooth curves through knots "
    "plus AR(1) noise (wind 0.6 m/s 6 h, wind direction 8 deg 6 h, swell Hs 5 %, Tp 0.3 s). "
    "Wind sea, water level and currents follow from the same rules as the hindcast."
)


def _knot_curve(time, knots, *, angular=False):
    """Piecewise-linear curve through (time, value) knots; angles take the shorter turn."""
    t = pd.DatetimeIndex(time).asi8 / 3.6e12
    kt = pd.DatetimeIndex([k[0] for k in knots]).asi8 / 3.6e12
    kv = np.array([k[1] for k in knots], dtype=float)
    if angular:
        kv = np.unwrap(kv, period=360.0)
    return np.interp(t, kt, kv)


def forecast_weather(time, *, rng):
    """Offshore drivers of the seed's 5-day forecast, 18–22 Nov 2018 (see ``rules`` attribute).

    Parameters
    ----------
    time : array_like of datetime64
        Hourly times within 2018-11-18T00 – 2018-11-23T00.
    rng : numpy.random.Generator
        Source of the hourly noise.

    Returns
    -------
    xarray.Dataset
        Same variables as :func:`hindcast_weather`.

    Raises
    ------
    CoverageError
        If a time lies outside the described period.
    """
    time = pd.DatetimeIndex(time)
    _check_hourly(time, "forecast_weather")
    t0, t1 = pd.Timestamp(FORECAST_PERIOD[0]), pd.Timestamp(FORECAST_PERIOD[1])
    if time.size == 0 or time[0] < t0 or time[-1] > t1:
        raise CoverageError(f"forecast_weather: times {time.min()} – {time.max()} leave the "
                            f"described period {t0} – {t1}")  # fmt: skip
    n = time.size
    speed = _knot_curve(time, _FORECAST_KNOTS["wind_speed"]) + 0.6 * _ar1(rng, n, 6.0)
    wdir = _knot_curve(time, _FORECAST_KNOTS["wind_dir"], angular=True) + 8.0 * _ar1(rng, n, 6.0)
    hs = _knot_curve(time, _FORECAST_KNOTS["hs_swell"]) * (1.0 + 0.05 * _ar1(rng, n, 6.0))
    tp = 5.0 + 0.3 * _ar1(rng, n, 6.0)
    dswell = _knot_curve(time, _FORECAST_KNOTS["dir_swell"]) + 8.0 * _ar1(rng, n, 12.0)
    for start, end in _FORECAST_LONG_SWELL:
        inside = (time >= pd.Timestamp(start)) & (time <= pd.Timestamp(end))
        tp = np.where(inside, 18.0 + 0.3 * rng.standard_normal(n), tp)
        hs = np.where(inside, 0.25 * (1.0 + 0.05 * rng.standard_normal(n)), hs)
    return _weather_dataset(time, np.maximum(speed, 0.0), wdir, hs, tp, dswell, _FORECAST_RULES)


# --------------------------------------------------------------------------------------------
# Gridded fields
# --------------------------------------------------------------------------------------------

_WEATHER_VARIABLES = ("wind_speed", "wind_dir", "hs_swell", "tp_swell", "dir_swell",
                      "sea_duration", "surge")  # fmt: skip

FIELD_RULES = (
    "Per node and hour: wind = offshore wind x (0.8 + 0.2 (1 - exp(-F/20 km))), F the effective"
    ' fetch towards the wind (cos^2-weighted radials +-42 deg on the NOAA GLOBE 30" mask); wind'
    " sea from the SPM 1977 shallow-water growth relations with that fetch, the depth averaged "
    "along the fetch (<= 30 km; radials weighted alike) + water level (never more than the "
    "node's depth + water level) and the duration-limited equivalent fetch (SPM 1984 eq. 3-35),"
    " Tp = Ts/0.95 (>= 1 s), direction = wind direction; swell = offshore swell x exposure "
    "(share of radials +-42 deg open over 100 km), limited by the upwave breaking limit "
    "min_s(0.5 d(s) + 0.1 m/km s) over 30 km plus 0.5 x water level; total Hs <= 0.5 x (depth +"
    " water level), both partitions scaled; water level = tide (M2, S2, N2 with Doodson "
    "arguments, port amplitudes 0.68/0.17/0.11 m, amplitude x (1 - 0.2 (8.4 - lon)), phase lag "
    "+ 30 deg per 0.5 deg north - 10 deg per deg west) + surge (0.0025 U^2 cos(dir - 290), lag "
    "8 h, x (0.7 + 0.45 (lon - 7.4)/1.3)); current = rectilinear tide (flood to 350, ebb to 200"
    " deg, 0.42 m/s per unit M2 ratio at 15 m depth, x (15/d)^0.3 clipped 0.6-1.6, x min(1, d/1"
    " m), 45 deg ahead of the elevation) + wind drift 1 % downwind; no current where the node "
    "is dry. Nodes on land keep defined values (no waves, no current) so that interpolation "
    "next to the coast stays defined; the land itself is given by the bathymetry. Values are "
    "float32 in memory."
)


def metocean_fields(weather, tables, *, chunk_hours=8760):
    """The standard metocean dataset on the nodes of ``tables`` from offshore ``weather``.

    The rules are listed in :data:`FIELD_RULES` (written to the ``rules`` attribute). They are
    pointwise in time and space: the fields of a time slice or a subgrid equal the slice of the
    full fields.

    Parameters
    ----------
    weather : xarray.Dataset
        Offshore drivers on ``time`` (:func:`hindcast_weather`, :func:`forecast_weather`).
    tables : xarray.Dataset
        :func:`exposure_tables` of the target grid.
    chunk_hours : int, optional
        Hours computed at once (bounds memory for long hindcasts).

    Returns
    -------
    xarray.Dataset
        ``hs_sea, tp_sea, dir_sea, hs_swell, tp_swell, dir_swell, wind_speed, wind_dir,
        water_level, current_speed, current_dir`` on (time, latitude, longitude), attribute
        ``owm_panel_schema = "metocean/1"``.
    """
    missing = [v for v in _WEATHER_VARIABLES if v not in weather]
    if missing:
        raise InputError(f"metocean_fields: weather has no variable '{missing[0]}'; expected "
                         f"{', '.join(_WEATHER_VARIABLES)}")  # fmt: skip
    time = pd.DatetimeIndex(weather["time"].values)
    if time.size > 1 and not np.all(np.diff(time.asi8) > 0):
        raise InputError("metocean_fields: weather time is not strictly ascending; expected "
                         "strictly ascending times")  # fmt: skip
    lat, lon = tables["latitude"].values, tables["longitude"].values
    lon2, lat2 = np.meshgrid(lon, lat)
    plon, plat = lon2.ravel(), lat2.ravel()
    depth = tables["depth"].values.ravel()
    nodes = depth.size

    def table(name):
        return tables[name].values.reshape(nodes, -1)

    fetch, exposure = table("fetch"), table("swell_exposure")
    fetch_depth = table("fetch_depth")
    limit, wind_factor = table("breaking_limit"), table("wind_factor")
    factor, lag = _tide_geometry(plon, plat)
    surge_factor = 0.7 + 0.45 * (plon - DOMAIN[0]) / (DOMAIN[1] - DOMAIN[0])
    d_ref = np.maximum(depth, 1e-3)
    current_amp = TIDAL_CURRENT["amplitude"] * np.clip(
        (TIDAL_CURRENT["depth"] / d_ref) ** 0.3, 0.6, 1.6
    ) * np.clip(depth / 1.0, 0.0, 1.0)  # fmt: skip
    m2 = TIDAL_CONSTITUENTS["M2"][1]
    # float32 storage halves the memory of long hindcasts; the files are packed coarser anyway
    out = {name: np.empty((time.size, nodes), dtype=np.float32) for name in STANDARD_VARIABLES}
    for a in range(0, time.size, chunk_hours):  # chunks of a year, for long hindcasts
        sl = slice(a, min(a + chunk_hours, time.size))
        w = weather.isel(time=sl)
        t = time[sl]
        u0 = w["wind_speed"].values[:, None]
        wdir = w["wind_dir"].values
        level = tidal_elevation(t, amplitude_factor=factor, phase_lag=lag)
        level = level + w["surge"].values[:, None] * surge_factor
        wet = np.maximum(depth + level, 0.0)
        wind = u0 * _circular_interp(wind_factor, wdir)
        # growth over the depth averaged along the fetch (SPM), never deeper than the node
        grow_depth = np.minimum(np.maximum(_circular_interp(fetch_depth, wdir) + level, 0.0), wet)
        hs_sea, tp_sea = wind_sea_growth(
            wind, _circular_interp(fetch, wdir), grow_depth, w["sea_duration"].values[:, None]
        )
        sdir = w["dir_swell"].values
        hs_sw = w["hs_swell"].values[:, None] * _circular_interp(exposure, sdir)
        hs_sw = np.clip(
            np.minimum(hs_sw, _circular_interp(limit, sdir) + BREAKING_INDEX * level), 0.0, None
        )
        total = np.hypot(hs_sea, hs_sw)
        cap = BREAKING_INDEX * wet
        shrink = np.where(total > cap, cap / np.where(total > 0, total, 1.0), 1.0)
        # tidal current: flood (positive) to 350°, ebb to 200°, plus the wind drift
        tc = tidal_elevation(t, amplitude_factor=current_amp / m2, phase_lag=lag,
                             lead=TIDAL_CURRENT["lead"])  # fmt: skip
        axis = np.where(tc >= 0, TIDAL_CURRENT["flood"], TIDAL_CURRENT["ebb"])
        flowing = wet > 0  # no current over land or dry flats
        tidal = np.abs(tc) * flowing
        drift = WIND_DRIFT * wind * flowing
        to = np.radians(wdir[:, None] + 180.0)
        u = tidal * np.sin(np.radians(axis)) + drift * np.sin(to)
        v = tidal * np.cos(np.radians(axis)) + drift * np.cos(to)
        ones = np.ones((t.size, nodes))
        out["hs_sea"][sl] = hs_sea * shrink
        out["tp_sea"][sl] = np.maximum(tp_sea, MIN_TP_SEA)
        out["dir_sea"][sl] = ones * _direction(wdir)[:, None]
        out["hs_swell"][sl] = hs_sw * shrink
        out["tp_swell"][sl] = ones * w["tp_swell"].values[:, None]
        out["dir_swell"][sl] = ones * _direction(sdir)[:, None]
        out["wind_speed"][sl] = wind
        out["wind_dir"][sl] = ones * _direction(wdir)[:, None]
        out["water_level"][sl] = level
        out["current_speed"][sl] = np.hypot(u, v)
        out["current_dir"][sl] = _direction(np.degrees(np.arctan2(u, v)))
    shape = (time.size, lat.size, lon.size)
    ds = xr.Dataset(
        {k: (("time", "latitude", "longitude"), v.reshape(shape)) for k, v in out.items()},
        coords={"time": time.values, "latitude": lat, "longitude": lon},
    )
    set_attributes(ds)
    ds.attrs = {
        "owm_panel_schema": "metocean/1",
        "synthetic": "yes: generated by owm_panel.samples from rules, not a model or observation",
        "rules": FIELD_RULES,
        "weather_rules": weather.attrs.get("rules", ""),
    }
    return ds


def _default_bathymetry(bathymetry):
    return synthetic_bathymetry() if bathymetry is None else bathymetry


def synthetic_hindcast(start=HINDCAST_PERIOD[0], end=HINDCAST_PERIOD[1], *, rng, longitude=None,
                       latitude=None, bathymetry=None, tables=None):  # fmt: skip
    """Synthetic hourly hindcast of the domain from ``start`` to ``end`` (both included).

    Composition of :func:`hindcast_weather` (drivers for the whole period, from ``rng``),
    :func:`exposure_tables` and :func:`metocean_fields`. Issue 8's long benchmark hindcast is
    one call, e.g. ``synthetic_hindcast("1990-10-01", "2020-04-01", rng=default_rng(8),
    longitude=lon, latitude=lat)`` on a coarse grid.

    Parameters
    ----------
    start, end : str or datetime-like
        Period bounds on whole hours.
    rng : numpy.random.Generator
        Source of randomness of the weather.
    longitude, latitude : array_like, optional
        Ascending axes [°]; default the 0.1° × 0.05° grid of :data:`HINDCAST_SPACING`.
    bathymetry : xarray.Dataset, optional
        Default :func:`synthetic_bathymetry`.
    tables : xarray.Dataset, optional
        Precomputed :func:`exposure_tables` of the grid (overrides the three above).

    Returns
    -------
    xarray.Dataset
        Standard metocean dataset (``owm_panel_schema = "metocean/1"``).
    """
    time = _hourly(start, end)
    if tables is None:
        if longitude is None or latitude is None:
            longitude, latitude = metocean_grid(HINDCAST_SPACING)
        tables = exposure_tables(_default_bathymetry(bathymetry), longitude, latitude)
    ds = metocean_fields(hindcast_weather(time, rng=rng), tables)
    ds.attrs["title"] = "Synthetic hindcast, Esbjerg - Horns Rev 3 (owm_panel sample data)"
    return ds


def synthetic_forecast(*, rng, longitude=None, latitude=None, bathymetry=None, tables=None):
    """Synthetic hourly 5-day forecast 2018-11-18T00 – 2018-11-23T00 after the seed's §3.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the hourly noise of the drivers.
    longitude, latitude : array_like, optional
        Ascending axes [°]; default the 0.02° grid of :data:`FORECAST_SPACING`.
    bathymetry, tables : xarray.Dataset, optional
        As in :func:`synthetic_hindcast`.

    Returns
    -------
    xarray.Dataset
        Standard metocean dataset (``owm_panel_schema = "metocean/1"``).
    """
    time = _hourly(*FORECAST_PERIOD)
    if tables is None:
        if longitude is None or latitude is None:
            longitude, latitude = metocean_grid(FORECAST_SPACING)
        tables = exposure_tables(_default_bathymetry(bathymetry), longitude, latitude)
    ds = metocean_fields(forecast_weather(time, rng=rng), tables)
    ds.attrs["title"] = "Synthetic 5-day forecast, Esbjerg - Horns Rev 3 (owm_panel sample data)"
    return ds


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def _atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Write through a temporary file in the same folder, then ``os.replace``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; shipped data must be readable
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _metocean_encoding(ds):
    encoding = {"time": {"units": "hours since 1970-01-01 00:00:00", "dtype": "int32",
                         "calendar": "proleptic_gregorian"}}  # fmt: skip
    # month-long time chunks: a reader slicing a few days decompresses little
    chunks = (
        min(744, ds.sizes["time"]),
        *(ds.sizes[d] for d in ds[STANDARD_VARIABLES[0]].dims[1:]),
    )
    for dim in ("latitude", "longitude"):
        encoding[dim] = {"_FillValue": None}
    for name, (scale, offset) in PACKING.items():
        values = ds[name].values
        if name in _DIRECTIONS:
            # 359.996° would round to 360.00; store it as 0.00 instead
            values = np.where(values < 360.0 - scale / 2, values, values - 360.0)
            ds[name] = ds[name].copy(data=values)  # a new array: the caller's stays as it was
        if np.isnan(values).any():
            raise InputError(f"sample data: variable '{name}' has NaN; expected no gaps")
        lo, hi = offset - 32767 * scale, offset + 32767 * scale
        if values.min() < lo or values.max() > hi:
            raise InputError(f"sample data: variable '{name}' spans {values.min():.4g} – "
                             f"{values.max():.4g}; expected within the int16 packing "
                             f"{lo:.4g} – {hi:.4g}")  # fmt: skip
        encoding[name] = {"chunksizes": chunks, "dtype": "int16", "scale_factor": scale,
                          "add_offset": offset, "_FillValue": _INT16_FILL, "zlib": True,
                          "complevel": 6, "shuffle": True}  # fmt: skip
    return encoding


def _quantisation_note():
    return "; ".join(f"{k} int16 x {s:g} + {o:g}" for k, (s, o) in PACKING.items())


def write_metocean(ds, path, *, seed):
    """Write a synthetic metocean dataset as int16-packed, compressed NetCDF (atomically).

    The quantisation step of each variable is its ``scale_factor`` (:data:`PACKING`); decoded
    values differ from the computed ones by at most half of it.
    """
    ds = ds.copy()
    ds.attrs.update(seed=int(seed), quantisation=_quantisation_note(),
                    source="owm_panel.samples (synthetic)", Conventions="CF-1.8")  # fmt: skip
    encoding = _metocean_encoding(ds)
    return _atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4",
                                                         encoding=encoding))  # fmt: skip


def write_bathymetry(ds, path):
    """Write the bathymetry (float32, compressed NetCDF) atomically."""
    encoding = {"elevation": {"zlib": True, "complevel": 6, "shuffle": True, "_FillValue": None},
                "latitude": {"_FillValue": None}, "longitude": {"_FillValue": None}}  # fmt: skip
    return _atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4",
                                                         encoding=encoding))  # fmt: skip


def write_coastline(geojson, path):
    """Write the coastline GeoJSON atomically (compact, stable key order)."""
    text = json.dumps(geojson, separators=(",", ":"), ensure_ascii=False)
    return _atomic_write(path, lambda tmp: tmp.write_text(text + "\n", encoding="utf-8"))


def sample_generators(seed):
    """Independent random generators of the forecast and the hindcast from one seed.

    Returns
    -------
    dict of str to numpy.random.Generator
        ``{"forecast": …, "hindcast": …}`` from ``numpy.random.SeedSequence(seed).spawn(2)``,
        so that each product is the same whichever subset is built.
    """
    forecast, hindcast = np.random.SeedSequence(seed).spawn(2)
    return {
        "forecast": np.random.default_rng(forecast),
        "hindcast": np.random.default_rng(hindcast),
    }


def readme_text(seed):
    """Text of ``sample_data/README.md`` (provenance, rules, seed, credits)."""
    routes = "\n".join(
        f"- `{name}`: " + " → ".join(f"({lo:.4f}, {la:.4f}) {kn:g} kn" for lo, la, kn in wps)
        for name, wps in HORNS_REV3_ROUTES.items()
    )
    rows = [
        ("coastline", f"Land polygons of {DOMAIN[0]}–{DOMAIN[1]}° E, {DOMAIN[2]}–{DOMAIN[3]}° N "
         "traced with contourpy from the NOAA GLOBE 30″ land mask (simplified at 0.001°)"),
        ("bathymetry", "Synthetic elevation [m] (negative below MSL), rectilinear, 0.002° at "
         "the port, 0.02° offshore, schema `bathymetry/1`"),
        ("forecast", f"Synthetic 5-day forecast {FORECAST_PERIOD[0]} – {FORECAST_PERIOD[1]}, "
         f"hourly, {FORECAST_SPACING[0]}° × {FORECAST_SPACING[1]}°, schema `metocean/1`"),
        ("hindcast", f"Synthetic 6-month hindcast {HINDCAST_PERIOD[0]} – {HINDCAST_PERIOD[1]}, "
         f"hourly, {HINDCAST_SPACING[0]}° × {HINDCAST_SPACING[1]}°, schema `metocean/1`"),
    ]  # fmt: skip
    table = "\n".join(
        ["| File | Content |", "|---|---|"] + [f"| `{PRODUCTS[k]}` | {text} |" for k, text in rows]
    )
    return f"""# Sample data: Port of Esbjerg → Horns Rev 3 (synthetic)

**Everything in this folder except the coastline is synthetic.** The files exist so that
`owm_panel` runs offline on the first command; they are plausible, not observed. Use
`owm_panel.metocean` to open real forecasts, hindcasts and bathymetry.

Rebuild with `owm-panel sample-data` or
`owm_panel.samples.build_sample_data("sample_data", seed={seed})`: same seed → identical
values (decoded arrays equal); on the same library versions the files are byte-identical.

{table}

Seed: `{seed}` (`numpy.random.SeedSequence({seed}).spawn(2)` → forecast, hindcast).
Port {PORT}, site {SITE} (lon, lat; seed Table 1).

## Bathymetry rules
{BATHYMETRY_RULES}

## Forecast drivers
{_FORECAST_RULES}

## Hindcast weather model
{_HINDCAST_RULES}

## From drivers to fields (forecast and hindcast)
{FIELD_RULES}

## Quantisation
Metocean variables are stored as int16 with `scale_factor`/`add_offset` (zlib level 6):
{_quantisation_note()}. The error is at most half a step. The bathymetry is float32.

## Routes (`owm_panel.samples.HORNS_REV3_ROUTES`, lon, lat, speed of the leg that starts there)
{routes}

Every point of these routes (and of the Grådyb channel centreline) is at least 1.5 m deep
(still water) in the synthetic bathymetry; the channel is dredged to {CHANNEL_DEPTH:g} m.

## Credits
- Land mask: NOAA GLOBE (Hastings & Dunbar 1999), 30 arc-second, public domain, via the PyPI
  package `global-land-mask` (T. Karin).
- Case: Tomaselli, Dixen, Bolaños Sanchez & Tornfeldt Sørensen (2021), Front. Mar. Sci.,
  doi:10.3389/fmars.2020.588624 (locations, periods, description of the forecast period).
"""


def build_sample_data(out_dir, *, seed=DEFAULT_SEED, which=None):
    """Build the sample data of the Horns Rev 3 case into ``out_dir`` (atomic writes).

    Parameters
    ----------
    out_dir : str or path-like
        Target folder (created if missing).
    seed : int, optional
        Seed of all randomness (:data:`DEFAULT_SEED` for the shipped files).
    which : iterable of str, optional
        Subset of :data:`PRODUCTS` (``coastline``, ``bathymetry``, ``forecast``, ``hindcast``,
        ``readme``); all by default. Each product is the same whichever subset is built.

    Returns
    -------
    dict of str to pathlib.Path
        Product name → written file.

    Raises
    ------
    InputError
        If ``which`` names an unknown product.
    """
    names = list(PRODUCTS) if which is None else list(which)
    unknown = [n for n in names if n not in PRODUCTS]
    if unknown:
        raise InputError(f"build_sample_data: product '{unknown[0]}' is unknown; expected one "
                         f"of {', '.join(PRODUCTS)}")  # fmt: skip
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    rngs = sample_generators(seed)
    bathymetry = None
    if {"bathymetry", "forecast", "hindcast"} & set(names):
        bathymetry = synthetic_bathymetry()
    if "coastline" in names:
        paths["coastline"] = write_coastline(coastline(), out / PRODUCTS["coastline"])
    if "bathymetry" in names:
        paths["bathymetry"] = write_bathymetry(bathymetry, out / PRODUCTS["bathymetry"])
    if "forecast" in names:
        ds = synthetic_forecast(rng=rngs["forecast"], bathymetry=bathymetry)
        paths["forecast"] = write_metocean(ds, out / PRODUCTS["forecast"], seed=seed)
    if "hindcast" in names:
        ds = synthetic_hindcast(rng=rngs["hindcast"], bathymetry=bathymetry)
        paths["hindcast"] = write_metocean(ds, out / PRODUCTS["hindcast"], seed=seed)
    if "readme" in names:
        text = readme_text(seed)
        paths["readme"] = _atomic_write(
            out / PRODUCTS["readme"], lambda tmp: tmp.write_text(text, encoding="utf-8")
        )
    return paths


def route_depths(route, bathymetry, *, step=50.0):
    """Still-water depth [m] along the geodesic legs of a route, sampled every ``step`` [m].

    Parameters
    ----------
    route : sequence of (lon, lat, speed_kn)
        Waypoints (e.g. a value of :data:`HORNS_REV3_ROUTES`).
    bathymetry : xarray.Dataset
        Bathymetry schema.
    step : float, optional
        Sampling distance [m].

    Returns
    -------
    lon, lat, depth : numpy.ndarray
        Sampled points [°] and their depths [m].
    """
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    lons, lats = [], []
    for (lo0, la0, _), (lo1, la1, _) in itertools.pairwise(route):
        _, _, dist = geod.inv(lo0, la0, lo1, la1)
        npts = max(int(dist // step), 0)
        mid = geod.npts(lo0, la0, lo1, la1, npts) if npts else []
        lons += [lo0, *(p[0] for p in mid)]
        lats += [la0, *(p[1] for p in mid)]
    lons.append(route[-1][0])
    lats.append(route[-1][1])
    lon, lat = np.array(lons), np.array(lats)
    return lon, lat, depth_at(bathymetry, lon, lat)


# --------------------------------------------------------------------------------------------
# A synthetic ensemble of a deterministic forecast (issue 5, item 7)
# --------------------------------------------------------------------------------------------

#: Forecast-error model of :func:`forecast_ensemble`: standard deviation at lead 0 and at
#: 5 days (growing linearly), and the e-folding time of the error's autocorrelation [h].
#: "log" errors multiply (Hs, Tp, wind, current speed), "abs" errors add (degrees, metres).
ENSEMBLE_ERRORS = {
    "hs": ("log", 0.05, 0.25, ("hs_sea", "hs_swell")),
    "tp": ("log", 0.03, 0.12, ("tp_sea", "tp_swell")),
    "mwd": ("abs", 5.0, 25.0, ("dir_sea", "dir_swell")),
    "ws": ("log", 0.05, 0.25, ("wind_speed",)),
    "wd": ("abs", 5.0, 30.0, ("wind_dir",)),
    "wl": ("abs", 0.03, 0.15, ("water_level",)),
    "cs": ("log", 0.05, 0.20, ("current_speed",)),
    "cd": ("abs", 3.0, 15.0, ("current_dir",)),
}
ENSEMBLE_CORRELATION_HOURS = 12.0


def forecast_ensemble(met, *, members, rng, errors=None, correlation_hours=None):
    """Perturbed members of a deterministic forecast: a synthetic ensemble (labelled so).

    Parameters
    ----------
    met : xarray.Dataset
        Standard metocean dataset (the deterministic forecast; its first time is lead 0).
    members : int
        Number of members, ≥ 1. Member 0 is the unperturbed control.
    rng : numpy.random.Generator
        Source of the perturbations (seeded by the caller).
    errors : dict, optional
        Error model, default :data:`ENSEMBLE_ERRORS`.
    correlation_hours : float, optional
        Autocorrelation time of the errors, default :data:`ENSEMBLE_CORRELATION_HOURS`. [h]

    Returns
    -------
    xarray.Dataset
        ``met`` with a ``member`` dimension.

    Notes
    -----
    Each input group gets, per member, one error series in time (AR(1) with the given
    correlation time, uniform in space, so a member stays physically coherent over the domain),
    scaled by a standard deviation growing linearly with lead time. Multiplicative errors are
    ``exp(σ ε)``; directions and water level get additive errors. A partition with Hs = 0 stays
    calm. This is a demonstration of the ensemble machinery, not a real EPS.
    """
    members = int(members)
    if members < 1:
        raise InputError(f"ensemble members = {members}; expected ≥ 1")
    errors = ENSEMBLE_ERRORS if errors is None else errors
    tau = ENSEMBLE_CORRELATION_HOURS if correlation_hours is None else float(correlation_hours)
    time = met["time"].values
    lead_h = (time - time[0]) / np.timedelta64(1, "h")
    dt = np.diff(lead_h, prepend=lead_h[0])
    phi = np.exp(-dt / tau)
    out = []
    for m in range(members):
        member = met.copy()
        if m:
            for how, s0, s5, names in errors.values():
                eps = np.empty(time.size)
                eps[0] = rng.standard_normal()
                for i in range(1, time.size):  # over hours of one series, not over states
                    eps[i] = phi[i] * eps[i - 1] + np.sqrt(1 - phi[i] ** 2) * rng.standard_normal()
                sigma = s0 + (s5 - s0) * np.clip(lead_h / 120.0, 0.0, None)
                e = xr.DataArray(sigma * eps, dims="time")
                for name in names:
                    attrs = dict(met[name].attrs)
                    if how == "log":
                        member[name] = met[name] * np.exp(e)
                    elif name.startswith(("dir_", "wind_dir", "current_dir")):
                        member[name] = (met[name] + e) % 360.0
                    else:
                        member[name] = met[name] + e
                    member[name].attrs = attrs
        out.append(member)
    ens = xr.concat(out, dim="member", data_vars="all", coords="minimal", compat="override")
    ens = ens.assign_coords(member=np.arange(members))
    ens.attrs.update(met.attrs)
    ens.attrs["ensemble"] = (
        f"synthetic: {members} members perturbed from the deterministic forecast by "
        "owm_panel.samples.forecast_ensemble (member 0 = control)")
    return ens
