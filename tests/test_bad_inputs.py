"""The catalogue of bad inputs (issue 9, item 1), as the user meets them: through the CLI.

Every case makes one bad input in a temporary folder from the shipped samples, runs the command
a planner would run, and checks

- the outcome: exit code 2 and exactly one line on stderr, ``owm-panel: error: …``, that names
  the file, key or variable, the value found and what was expected (the regex of the case); or,
  for inputs that are not errors by design (no data on part of the route, states outside the
  RAO table), exit code 0 with a warning line saying what was flagged and how it was counted;
- that nothing was written: the ``--out`` path does not exist and no temporary file is left;
- that nothing was changed: every input file (the case's and the shipped samples) has the same
  SHA-256 before and after.

The missing-data policy (docs/missing_data.md) is tested end to end at the bottom.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from owm_panel import cli, compare, metocean, windows
from owm_panel.errors import InputError
from owm_panel.scenario import Scenario, load_results, run, write_groups

SAMPLES = Path(__file__).resolve().parents[1] / "sample_data"
MET = SAMPLES / "horns_rev3_forecast.nc"
BATHY = SAMPLES / "horns_rev3_bathymetry.nc"
CTV = SAMPLES / "demo_ctv.nc"
ROUTE = ("out = [[8.400, 55.480, 8.0], [8.372, 55.479, 8.0], [8.338, 55.467, 8.0], "
         "[8.325, 55.452, 21.0], [8.270, 55.435, 21.0], [7.744, 55.650, 0.0]]")
SITE = (7.744, 55.65)


def base_toml(metocean_path=MET, bathymetry_path=BATHY, vessel_path=CTV):
    """The shipped forecast scenario on two days, data paths pointing at the samples."""
    text = (SAMPLES / "horns_rev3_forecast.toml").read_text()
    assert ROUTE in text and 'end = "2018-11-22"' in text
    text = text.replace('end = "2018-11-22"', 'end = "2018-11-19"')
    text = text.replace('metocean = ["horns_rev3_forecast.nc"]', f'metocean = ["{metocean_path}"]')
    text = text.replace('bathymetry = "horns_rev3_bathymetry.nc"',
                        f'bathymetry = "{bathymetry_path}"')
    return text.replace('vessel = "demo_ctv.nc"', f'vessel = "{vessel_path}"')


def edited(old, new, *more, **paths):
    """A maker: the base scenario with text replacements (old, new, old, new, …)."""
    def make(tmp):
        text = base_toml(**paths)
        pairs = (old, new, *more)
        for a, b in zip(pairs[::2], pairs[1::2], strict=True):
            assert a in text, a
            text = text.replace(a, b, 1)
        (tmp / "plan.toml").write_text(text)
        return ["run", str(tmp / "plan.toml"), "--out", str(tmp / "out" / "res.nc"), "--quiet"]
    return make


def with_file(name, writer, *, key, old=None, new=None):
    """A maker: write a bad data file with ``writer(path)``, point the scenario's ``key`` at it."""
    def make(tmp):
        path = tmp / name
        writer(path)
        text = base_toml(**{key: path})
        if old is not None:
            assert old in text, old
            text = text.replace(old, new, 1)
        (tmp / "plan.toml").write_text(text)
        return ["run", str(tmp / "plan.toml"), "--out", str(tmp / "out" / "res.nc"), "--quiet"]
    return make


# --- bad metocean files, made from the shipped forecast -------------------------------------
def met_edit(fn):
    def write(path):
        with xr.open_dataset(MET) as ds:
            out = fn(ds.load())
        out.to_netcdf(path)
    return write


def _drop(name):
    return lambda ds: ds.drop_vars(name)


def _no_units(name):
    def fn(ds):
        del ds[name].attrs["units"]
        return ds
    return fn


def _times(index):
    def fn(ds):
        t = ds["time"].values.copy()
        t[list(index)] = t[list(index[::-1])] if len(index) == 2 else t[index[0] - 1]
        return ds.assign_coords(time=t)
    return fn


def _drop_hours(ds):
    keep = (ds["time"] < np.datetime64("2018-11-19T03")) | (ds["time"] > np.datetime64(
        "2018-11-19T15"))
    return ds.isel(time=np.flatnonzero(keep.values))


def _nan_records(ds):
    hours = (ds["time"] >= np.datetime64("2018-11-19T03")) & (ds["time"] <= np.datetime64(
        "2018-11-19T12"))
    for name in ("hs_sea", "hs_swell"):
        ds[name] = ds[name].where(~hours)
    return ds


def _undecoded_time(ds):
    return ds.assign_coords(time=np.arange(ds.sizes["time"], dtype=np.int32))


def _crop_west(ds):
    return ds.sel(longitude=slice(7.9, None))


def _all_nan(name):
    def fn(ds):
        ds[name] = ds[name].where(False)
        return ds
    return fn


def _bytes(data):
    return lambda path: path.write_bytes(data)


def _truncated(source, fraction=0.5):
    return lambda path: path.write_bytes(source.read_bytes()[: int(source.stat().st_size
                                                                   * fraction)])



# --- physically impossible metocean values (issue 21) ---------------------------------------
def _values(name, fn):
    """Replace variable ``name`` by ``fn(values)`` (stored unpacked: the sample's int16
    packing cannot hold the bad values)."""
    def edit(ds):
        ds[name] = ds[name].copy(data=fn(ds[name].values.astype(float)))
        ds[name].encoding = {}
        return ds
    return edit


def _at_one_state(value):
    """One state (the 30th time, the first grid point) set to ``value``."""
    def fn(v):
        v = v.copy()
        v[30, 0, 0] = value
        return v
    return fn


def _nora3_csv(text):
    return _bytes(text.encode())

# --- bad bathymetry and RAO files -----------------------------------------------------------
def bathy_edit(fn):
    def write(path):
        with xr.open_dataset(BATHY) as ds:
            fn(ds.load()).to_netcdf(path)
    return write


def _nan_at_site(ds):
    near = (abs(ds["longitude"] - SITE[0]) < 0.03) & (abs(ds["latitude"] - SITE[1]) < 0.03)
    ds["elevation"] = ds["elevation"].where(~near)
    return ds


def rao_edit(fn):
    def write(path):
        with xr.open_dataset(CTV) as ds:
            fn(ds.load()).to_netcdf(path)
    return write


def _rao_nan(ds):
    ds["rao_real"][2, 1, 3, 4, 10] = np.nan
    return ds


def _omega_swapped(ds):
    w = ds["omega"].values.copy()
    w[[20, 21]] = w[[21, 20]]
    return ds.assign_coords(omega=w)


def _rao_deep_only(ds):
    # the 5 and 35 m values relabelled 10 and 35 m: the route's water shallower than 10 m is
    # outside
    return ds.isel(depth=[1, 2]).assign_coords(depth=[10.0, 35.0])


# --- results files --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def results_file(tmp_path_factory):
    """A real results file written by ``owm-panel run --out`` (one day)."""
    tmp = tmp_path_factory.mktemp("results")
    (tmp / "plan.toml").write_text(base_toml().replace('end = "2018-11-19"',
                                                       'end = "2018-11-18"'))
    path = tmp / "res.nc"
    assert cli.main(["run", str(tmp / "plan.toml"), "--out", str(path), "--quiet"]) == 0
    return path


def results_case(fn):
    """A maker: derive a bad results file from the real one with ``fn(source, path)``."""
    def make(tmp, source):
        path = tmp / "bad_results.nc"
        fn(source, path)
        return ["windows", str(path)]
    make.needs_results = True
    return make


def _other_version(source, path):
    trips, grid = load_results(source)
    trips.attrs["owm_panel_schema"] = "trips/0"
    write_groups(path, {"/": trips, "windows": grid})


def _no_grid(source, path):
    trips, _ = load_results(source)
    write_groups(path, {"/": trips})


# --- the catalogue --------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    id: str
    make: object
    message: str
    exit_code: int = 2


S = "scenario '.*plan.toml': "
CASES = [
    # ---- scenario files
    Case("scenario-missing", lambda tmp: ["run", str(tmp / "nowhere.toml")],
         r"scenario file '.*nowhere.toml' does not exist$"),
    Case("scenario-not-toml", edited("[criteria]", "[criteria"),
         r"scenario file '.*plan.toml' is not valid TOML: .*line \d+"),
    Case("unknown-section", edited("[criteria]", "[critera]"),
         S + r"unknown key 'critera.msi_sail_out' \(did you mean 'criteria.msi_sail_out'\?\); "
             r"expected one of name, data.metocean"),
    Case("wrong-type-bool", edited("require_sail_in = true", 'require_sail_in = "yes"'),
         S + r"'criteria.require_sail_in' = 'yes'; expected true or false$"),
    Case("wrong-type-list", edited("departure_hours = [6, 7, 8, 9, 10, 11, 12]",
                                   "departure_hours = 6"),
         S + r"'schedule.departure_hours' = 6; expected a list \[h UTC\]$"),
    Case("wrong-type-working-hours", edited("working_hours = [6, 20]",
                                            'working_hours = ["6", "x"]'),
         S + r"'schedule.working_hours' = \['6', 'x'\]; expected \[first, last\] h UTC "
             r"within \[0, 24\]$"),
    Case("limit-out-of-range", edited("msi_sail_in = 50.0", "msi_sail_in = 0.0"),
         S + r"'criteria.msi_sail_in' = 0.0; expected a number in \(0, 100\] \[%\]$"),
    Case("limit-not-a-number", edited("msi_sail_out = 25.0", "msi_sail_out = nan"),
         S + r"'criteria.msi_sail_out' = nan; expected a number in \(0, 100\] \[%\]$"),
    Case("rung-spacing-out-of-range", edited("rung_spacing = 0.2", "rung_spacing = 2.0"),
         S + r"'criteria.rung_spacing' = 2.0; expected a number in \[0.05, 1\] \[m\]$"),
    Case("route-one-point", edited(ROUTE, "out = [[8.400, 55.480, 8.0]]"),
         S + r"'route.out' has 1 point\(s\); expected at least 2 \(port, …, site\)$"),
    Case("route-malformed-point", edited("[8.338, 55.467, 8.0]", "[8.338, 55.467]"),
         S + r"'route.out' point 2 = \[8.338, 55.467\]; expected \[lon °E, lat °N, speed kn\]$"),
    Case("leg-zero-length", edited("[8.270, 55.435, 21.0]", "[8.325, 55.452, 21.0]"),
         S + r"'route' is invalid: route 'sail-out' leg 3 from \(8.325, 55.452\) to "
             r"\(8.325, 55.452\) has length 0.00 m; expected a leg of non-zero length"),
    Case("leg-negative-speed", edited("[8.338, 55.467, 8.0]", "[8.338, 55.467, -8.0]"),
         S + r"'route' is invalid: route 'sail-out' leg 2 speed = -8.0 kn; expected > 0 on a "
             r"transit leg$"),
    Case("back-speed-zero", edited("back_speed_kn = 21.0", "back_speed_kn = 0.0"),
         S + r"'route.back_speed_kn' = 0.0; expected a number in \[0.5, 45\] \[kn\]$"),
    Case("landing-out-of-range", edited("landings = [180.0]", "landings = [360.0]"),
         S + r"'route.landings' contains 360.0; expected orientations in \[0, 360\) °$"),
    Case("departure-outside-working-hours", edited("departure_hours = [6, 7, 8, 9, 10, 11, 12]",
                                                   "departure_hours = [6, 21]"),
         S + r"'schedule.departure_hours' contains 21, outside the working hours 6–20 h UTC$"),
    Case("operation-longer-than-time-at-sea", edited("max_time_at_sea_hours = 9.0",
                                                     "max_time_at_sea_hours = 7.0"),
         S + r"'schedule.operation_hours' = 6 h makes a trip of 8.\d\d h \(sail-out 1.\d\d h "
             r"\+ work \+ sail-in 1.\d\d h\), longer than schedule.max_time_at_sea_hours = 7 h$"),
    Case("time-zone-unknown", edited('end = "2018-11-19"',
                                     'end = "2018-11-19"\ntime_zone = "Europe/Copenhagn"'),
         S + r"'schedule.time_zone' = 'Europe/Copenhagn'; expected an IANA time-zone name, "
             r"e.g. 'Europe/Copenhagen' or 'UTC'$"),
    Case("date-invalid", edited('end = "2018-11-19"', 'end = "2018-11-31"'),
         S + r"'schedule.end' = '2018-11-31'; expected a date YYYY-MM-DD$"),
    Case("metocean-file-missing", edited(f'metocean = ["{MET}"]', 'metocean = ["nowhere.nc"]'),
         r"file '.*nowhere.nc' does not exist$"),
    Case("period-not-covered", edited('end = "2018-11-19"', 'end = "2018-11-24"'),
         r"scenario period 2018-11-18T06:00 – 2018-11-24T21:00 is not covered by the metocean "
         r".*\(2018-11-18T00:00 – 2018-11-23T00:00\)$"),
    # ---- metocean files
    Case("metocean-missing-variable", with_file("met.nc", met_edit(_drop("current_dir")),
                                                key="metocean_path"),
         r"metocean file 'met.nc': has currents variables \(current_speed\) but no "
         r"'current_dir'; expected the whole group current_speed, current_dir$"),
    Case("metocean-no-units", with_file("met.nc", met_edit(_no_units("hs_swell")),
                                        key="metocean_path"),
         r"metocean file 'met.nc': variable 'hs_swell' has no units attribute; expected 'm'$"),
    Case("metocean-duplicate-time", with_file("met.nc", met_edit(_times([5])),
                                              key="metocean_path"),
         r"metocean file 'met.nc': 'time' is duplicated at index 5 \(2018-11-18T04:00 after "
         r"2018-11-18T04:00\); expected strictly increasing times$"),
    Case("metocean-unsorted-time", with_file("met.nc", met_edit(_times([7, 8])),
                                             key="metocean_path"),
         r"metocean file 'met.nc': 'time' is unsorted at index 8 \(2018-11-18T07:00 after "
         r"2018-11-18T08:00\); expected strictly increasing times$"),
    Case("metocean-gap-in-time", with_file("met.nc", met_edit(_drop_hours), key="metocean_path"),
         r"metocean file 'met.nc': variable 'hs_sea' has a gap of 0 days 14:00:00 from "
         r"2018-11-19T02:00 to 2018-11-19T16:00; expected at most max_gap = 0 days 06:00:00$"),
    Case("metocean-missing-records", with_file("met.nc", met_edit(_nan_records),
                                               key="metocean_path"),
         r"metocean file 'met.nc': variable 'hs_sea' has a gap of 0 days 11:00:00 from "
         r"2018-11-19T02:00 to 2018-11-19T13:00; expected at most max_gap"),
    Case("metocean-variable-all-nan", with_file("met.nc", met_edit(_all_nan("wind_speed")),
                                                key="metocean_path"),
         r"metocean file 'met.nc': variable 'wind_speed' has no valid value; expected data$"),
    Case("metocean-time-not-decoded", with_file("met.nc", met_edit(_undecoded_time),
                                                key="metocean_path"),
         r"metocean file 'met.nc': 'time' has dtype int32 \(not decoded\); expected CF times"),
    Case("metocean-route-outside-grid", with_file("met.nc", met_edit(_crop_west),
                                                  key="metocean_path"),
         r"outside the metocean .*coverage"),
    Case("metocean-not-netcdf", with_file("met.nc", _bytes(b"time,hs\n1,2\n"),
                                          key="metocean_path"),
         r"metocean file '.*met.nc': (cannot be read as NetCDF|has none of the known)"),
    Case("metocean-truncated", with_file("met.nc", _truncated(MET), key="metocean_path"),
         r"metocean file '.*met.nc': cannot be read as NetCDF \(.*\); expected a NetCDF file$"),
    # ---- bathymetry
    Case("route-over-land", edited(ROUTE, "out = [[8.400, 55.480, 8.0], [8.420, 55.400, 21.0], "
                                          "[7.744, 55.650, 0.0]]",
                                   "max_time_at_sea_hours = 9.0", "max_time_at_sea_hours = 12.0"),
         r"scenario '.*': 'route.out' leg 0 from \(8.4, 55.48\) to \(8.42, 55.4\) "
         r"crosses land at \(8.4\d+° E, 55.4\d+° N\): still-water depth -?\d+.\d\d m in "
         r"bathymetry file 'horns_rev3_bathymetry.nc'; expected water all along the route$"),
    Case("no-depth-at-site", with_file("bathy.nc", bathy_edit(_nan_at_site),
                                       key="bathymetry_path"),
         r"scenario '.*': 'route.out' leg 4 from \(8.27, 55.435\) to \(7.744, 55.65\) "
         r"has no depth at \(7.7\d+° E, 55.6\d+° N\) in bathymetry file 'bathy.nc' \(NaN\); "
         r"expected water all along the route$"),
    Case("bathymetry-no-elevation", with_file(
        "bathy.nc", bathy_edit(lambda ds: ds.rename(elevation="height")), key="bathymetry_path"),
        r"bathymetry file 'bathy.nc': has no variable elevation, depth, .*\(variables "
        r"\['height'\]\); expected one of them$"),
    Case("bathymetry-is-metocean", with_file("bathy.nc", lambda p: p.write_bytes(
        MET.read_bytes()), key="bathymetry_path"),
        r"bathymetry file 'bathy.nc': owm_panel_schema is 'metocean/1'; expected "
        r"'bathymetry/1'$"),
    # ---- RAO database
    Case("rao-missing-dof", with_file("ctv.nc", rao_edit(lambda ds: ds.isel(dof=[0, 1, 2, 3, 4])),
                                      key="vessel_path"),
         r"RAO file '.*ctv.nc': variable 'rao_real' has no dof 'yaw'; expected surge, sway, "
         r"heave, roll, pitch, yaw$"),
    Case("rao-nan", with_file("ctv.nc", rao_edit(_rao_nan), key="vessel_path"),
         r"RAO file '.*ctv.nc': variable 'rao' has value \(?nan\+?-?[\d.e+-]+j\)? at dof=heave, "
         r"depth=5.0, speed=4.63, heading=90.0, omega=[\d.]+; expected finite numbers$"),
    Case("rao-omega-not-increasing", with_file("ctv.nc", rao_edit(_omega_swapped),
                                               key="vessel_path"),
         r"RAO file '.*ctv.nc': coordinate 'omega' is not strictly increasing \([\d.]+ then "
         r"[\d.]+\); expected strictly increasing \[rad/s\]$"),
    Case("rao-not-a-rao-file", with_file("ctv.nc", lambda p: p.write_bytes(MET.read_bytes()),
                                         key="vessel_path"),
         r"RAO file '.*ctv.nc': NetCDF with variables .*; expected 'rao_real'/'rao_imag' "),
    Case("rao-truncated", with_file("ctv.nc", _truncated(CTV), key="vessel_path"),
         r"RAO file '.*ctv.nc': cannot be opened as NetCDF \(.*\); expected a NetCDF file$"),
    Case("rao-text", with_file("ctv.nc", _bytes(b"hello\n"), key="vessel_path"),
         r"RAO file '.*ctv.nc': content starts with 'hello'; expected NetCDF"),
    # ---- results files (owm-panel windows)
    Case("results-missing", lambda tmp: ["windows", str(tmp / "nothing.nc")],
         r"results file '.*nothing.nc' does not exist$"),
    Case("results-other-version", results_case(_other_version),
         r"results file '.*bad_results.nc': owm_panel_schema = 'trips/0'; expected 'trips/1' "
         r"\(a file from another tool or version\)$"),
    Case("results-truncated", results_case(lambda s, p: _truncated(s, 0.6)(p)),
         r"results file '.*bad_results.nc' cannot be read \(.*\); expected a NetCDF file written "
         r"by owm-panel run \(a truncated file or another format\)$"),
    Case("results-is-metocean", lambda tmp: ["windows", str(MET)],
         r"results file '.*horns_rev3_forecast.nc': owm_panel_schema = 'metocean/1'; expected "
         r"'trips/1'"),
    Case("results-without-grid", results_case(_no_grid),
         r"results file '.*bad_results.nc' has no window grid \(group 'windows'\)"),
    # ---- where the results go
    Case("out-is-a-folder", lambda tmp: ["run", str(_plain(tmp)), "--out", str(tmp), "--quiet"],
         r"output file '.*': cannot be written \(is a folder\); expected a writable file path$"),
    Case("out-under-a-file", lambda tmp: ["run", str(_plain(tmp)), "--out",
                                          str(tmp / "plan.toml" / "res.nc"), "--quiet"],
         r"output file '.*plan.toml/res.nc': cannot be written \('.*plan.toml' is not a folder\); "
         r"expected a writable file path$"),
    # ---- physically impossible metocean values (issue 21)
    Case("metocean-hs-negative", with_file("met.nc", met_edit(_values(
        "hs_sea", _at_one_state(-0.5))), key="metocean_path"),
         r"metocean file 'met.nc': variable 'hs_sea' = -0.5 at 2018-11-19T06:00, 55.300° N, "
         r"7.400° E; expected a wave height \[m\] in \[0, 25\]$"),
    Case("metocean-hs-inf", with_file("met.nc", met_edit(_values(
        "hs_sea", _at_one_state(np.inf))), key="metocean_path"),
         r"metocean file 'met.nc': variable 'hs_sea' = inf at 2018-11-19T06:00, .*; expected a "
         r"wave height \[m\] in \[0, 25\]$"),
    Case("metocean-tp-zero", with_file("met.nc", met_edit(_values(
        "tp_sea", _at_one_state(0.0))), key="metocean_path"),
         r"metocean file 'met.nc': variable 'tp_sea' = 0.0 at 2018-11-19T06:00, .*; expected a "
         r"peak period \[s\] in \[1, 30\]$"),
    Case("metocean-tp-as-frequency", with_file("met.nc", met_edit(_values(
        "tp_sea", lambda v: 1.0 / v)), key="metocean_path"),
         r"metocean file 'met.nc': variable 'tp_sea' = 0\.\d+ at .*; expected a peak period "
         r"\[s\] in \[1, 30\] \(most values are below 1: frequencies 1/Tp \[Hz\] stored as "
         r"periods\?\)$"),
    Case("metocean-tp-too-short-for-hs", with_file("met.nc", met_edit(_values(
        "tp_sea", lambda v: np.full_like(v, 1.2))), key="metocean_path"),
         r"metocean file 'met.nc': hs_sea = \d.\d\d m with tp_sea = 1.20 s at .* is a "
         r"steepness Hs/Lp of \d.\d\d; expected at most 1/7 \(a mean period such as Tm01 or "
         r"Tm02 stored as Tp\?\)$"),
    Case("metocean-wind-too-strong", with_file("met.nc", met_edit(_values(
        "wind_speed", _at_one_state(120.0))), key="metocean_path"),
         r"variable 'wind_speed' = 120.0 at .*; expected a wind speed \[m/s\] in \[0, 75\]$"),
    Case("metocean-direction-out-of-range", with_file("met.nc", met_edit(_values(
        "dir_swell", _at_one_state(400.0))), key="metocean_path"),
         r"variable 'dir_swell' = 400.0 at .*; expected a direction \[°\] in \[-180, 360\]$"),
    Case("metocean-direction-in-radians", with_file("met.nc", met_edit(_values(
        "dir_sea", np.deg2rad)), key="metocean_path"),
         r"metocean file 'met.nc': variable 'dir_sea' lies in \[\d.\d\d, \d.\d\d\], every value "
         r"within 0–2π: radians labelled as degrees\?; expected degrees in \[-180, 360\]$"),
    Case("metocean-water-level", with_file("met.nc", met_edit(_values(
        "water_level", _at_one_state(30.0))), key="metocean_path"),
         r"variable 'water_level' = 30.0 at .*; expected a water level \[m\] in \[-15, 15\]$"),
    Case("metocean-current", with_file("met.nc", met_edit(_values(
        "current_speed", _at_one_state(20.0))), key="metocean_path"),
         r"variable 'current_speed' = 20.0 at .*; expected a current speed \[m/s\] in "
         r"\[0, 6\]$"),
    Case("nora3-csv-bad-row", with_file("nora3.csv", _nora3_csv(
        "time,hs,tp\n2018-11-18 00:00:00,1.0,6.0\n2018-11-18 01:00:00,1.0,6.0,9\n"),
        key="metocean_path"),
         r"metocean file '.*nora3.csv': cannot be parsed as CSV \(Error tokenizing data. C "
         r"error: Expected 3 fields in line 3, saw 4\); expected a metocean-api CSV$"),
    # ---- scenario values a vessel or a trip cannot have (issue 21)
    Case("leg-speed-a-unit-error", edited("21.0], [8.270, 55.435, 21.0]",
                                          "500.0], [8.270, 55.435, 21.0]"),
         S + r"'route.out' point 3 speed = 500.0 kn; expected at most 45 kn \(a crew transfer "
             r"vessel's top speed; a unit error\?\)$"),
    Case("back-speed-too-fast", edited("back_speed_kn = 21.0", "back_speed_kn = 50.0"),
         S + r"'route.back_speed_kn' = 50.0; expected a number in \[0.5, 45\] \[kn\]$"),
    Case("time-step-too-coarse", edited("time_step_s = 60.0", "time_step_s = 3600.0"),
         S + r"'schedule.time_step_s' = 3600.0; expected a number in \[1, 300\] \[s\]$"),
    Case("departure-hours-duplicated", edited("departure_hours = [6, 7, 8, 9, 10, 11, 12]",
                                              "departure_hours = [6, 7, 7, 7, 8]"),
         S + r"'schedule.departure_hours' contains 7 twice; expected each departure hour once$"),
    Case("chunk-days-zero", lambda tmp: ["run", str(_plain(tmp)), "--out", str(tmp / "r.nc"),
                                         "--chunk-days", "0", "--quiet"],
         r"--chunk-days 0; expected a whole number of days ≥ 1$"),
    Case("scenario-is-a-folder", lambda tmp: ["run", str(tmp)],
         r"scenario file '.*' is a folder; expected a scenario TOML file$"),
    # ---- command-line numbers (issue 21)
    Case("sensitivity-fraction-negative", lambda tmp: ["sensitivity", str(_plain(tmp)),
                                                       "--fraction", "-2"],
         r"--fraction -2.0; expected a relative perturbation in \(0, 0.9\], e.g. 0.1 for ±10 %$"),
    Case("sensitivity-fraction-nan", lambda tmp: ["sensitivity", str(_plain(tmp)),
                                                  "--fraction", "nan"],
         r"--fraction nan; expected a relative perturbation in \(0, 0.9\]"),
    Case("compare-msi-negative", lambda tmp: ["compare", str(_plain(tmp)), "--msi", "-5"],
         r"--msi -5.0; expected an MSI limit in \(0, 100\] \[%\]$"),
    Case("compare-bow-nan", lambda tmp: ["compare", str(_plain(tmp)), "--bow", "nan"],
         r"--bow nan; expected a bow-heave limit in \(0, 10\] \[m\]$"),
    # ---- motion logs (owm-panel validate, issue 21)
    Case("log-all-nan", lambda tmp: _log(tmp, "".join(
        f"2018-11-21T07:00:{s:02d},8.35,55.47,nan,nan,nan\n" for s in range(40))),
         r"motion log 'log.csv': record 2 heave_m = nan; expected a finite number in "
         r"\[-30, 30\]$"),
    Case("log-header-only", lambda tmp: _log(tmp, ""),
         r"motion log 'log.csv': has a header but no records; expected one row per time "
         r"time,lon,lat,heave_m,roll_deg,pitch_deg$"),
    Case("log-bad-heading", lambda tmp: _log(tmp, "2018-11-21T07:00:00,8.35,55.47,0,0,0,east\n",
                                             heading=True),
         r"motion log 'log.csv': row 2 heading_deg = 'east'; expected a heading \[°\] in every "
         r"row \(or no heading_deg column\)$"),
    Case("log-missing-heading", lambda tmp: _log(tmp, "2018-11-21T07:00:00,8.35,55.47,0,0,0\n",
                                                 heading=True),
         r"motion log 'log.csv': row 2 heading_deg = '\(missing\)'; expected a heading"),
    Case("log-nmea-nan-heave", lambda tmp: _nmea_log(tmp),
         r"motion log 'mru.nmea': record 1 heave_m = nan; expected a finite number"),
    # ---- memory estimated before it is spent (issue 21)
    Case("memory-above-the-limit", lambda tmp: ["run", str(_plain(tmp)), "--out",
                                                str(tmp / "r.nc"), "--memory-limit", "0.1"],
         r"scenario '.*plan.toml': the run would need about \d+ MB of memory \(7 trips × 541 "
         r"steps at once\) and a results file of \d+ MB; expected at most 102 MB "
         r"\(--memory-limit\): use --trips-only, --chunk-days N, a coarser "
         r"schedule.time_step_s \(now 60 s\), a cluster \(--dask tcp://host:8786\)$"),
    Case("compare-memory-above-the-limit",
         lambda tmp: ["compare", str(_plain(tmp)), "--memory-limit", "0.1"],
         r"scenario '.*plan.toml': the run would need about \d+ MB of memory \(7 trips × 541 "
         r"steps at once\) and a results file of \d+ MB; expected at most 102 MB "
         r"\(--memory-limit\): use a coarser schedule.time_step_s \(now 60 s\)$"),
    Case("memory-limit-nan", lambda tmp: ["run", str(_plain(tmp)), "--memory-limit", "nan"],
         r"--memory-limit nan; expected a limit in GB > 0$"),
    # ---- not errors by design: flagged, counted, warned (exit 0)
    Case("metocean-nan-block-on-route",
         with_file("met.nc", met_edit(lambda ds: _nan_block(ds)), key="metocean_path",
                   old='end = "2018-11-19"', new='end = "2018-11-20"'),
         r"owm-panel: warning: 3 of 21 trips unknown \(no data; never counted feasible\), "
         r"first 2018-11-20 06:00: no data in the sail-out at 06:\d\d \(55.4\d° N, 8.\d\d° E\): "
         r"hs_sea, tp_sea, dir_sea, hs_swell, .* are NaN$", exit_code=0),
    Case("metocean-hs-without-tp",
         with_file("met.nc", met_edit(lambda ds: _nan_block(ds, ("tp_swell",))),
                   key="metocean_path", old='end = "2018-11-19"', new='end = "2018-11-20"'),
         r"owm-panel: warning: 3 of 21 trips unknown \(no data; never counted feasible\), "
         r"first 2018-11-20 06:00: no data in the sail-out at 06:\d\d \(55.4\d° N, 8.\d\d° E\): "
         r"tp_swell is NaN$", exit_code=0),
    Case("rao-speed-outside-table", edited("21.0], [8.270, 55.435, 21.0]",
                                           "30.0], [8.270, 55.435, 30.0]"),
         r"owm-panel: warning: \d+ of \d+ states at sea \(\d+ %\) lie outside the RAO table "
         r"\(speed through the water 1\d.\d\d–15.\d\d m/s, table 0.00–12.35 m/s: \d+ states; "
         r"by phase: sail-out \d+\) and were clamped to its edge \(rao_clamped\)$", exit_code=0),
    Case("rao-depth-outside-table", with_file("ctv.nc", rao_edit(_rao_deep_only),
                                              key="vessel_path"),
         r"owm-panel: warning: \d+ of \d+ states at sea \(\d+ %\) lie outside the RAO table "
         r"\(depth \d.\d\d–9.\d\d m, table 10.00–35.00 m: \d+ states; by phase: .*\) and "
         r"were clamped to its edge \(rao_clamped\)$", exit_code=0),
]


def _plain(tmp):
    path = tmp / "plan.toml"
    path.write_text(base_toml().replace('end = "2018-11-19"', 'end = "2018-11-18"'))
    return path


def _log(tmp, rows, *, heading=False):
    header = "time,lon,lat,heave_m,roll_deg,pitch_deg" + (",heading_deg" if heading else "")
    (tmp / "log.csv").write_text(header + "\n" + rows)
    return ["validate", str(tmp / "log.csv"), str(_plain(tmp))]


def _nmea_log(tmp):
    def sentence(body):
        cs = 0
        for ch in body:
            cs ^= ord(ch)
        return f"${body}*{cs:02X}\n"

    (tmp / "mru.nmea").write_text(
        sentence("GPZDA,070000.00,21,11,2018,00,00")
        + sentence("GPGGA,070000.00,5528.2000,N,00821.0000,E,4,12,0.8,1.0,M,40.0,M,,")
        + sentence("PASHR,070000.000,315.00,T,1.50,2.00,nan,0.01,0.01,0.02,2,1"))
    return ["validate", str(tmp / "mru.nmea"), str(_plain(tmp))]


#: Where the NaN block of the missing-data cases lies: the Grådyb bar, crossed by the sail-out
#: about 20–45 min after leaving, on 20 Nov 05:00–09:00: only that morning's 06:00–08:00
#: departures meet it, on a day whose seven trips are all feasible with the shipped data.
BLOCK_LON, BLOCK_LAT = slice(8.20, 8.34), slice(55.40, 55.47)
BLOCK_TIME = slice(np.datetime64("2018-11-20T05"), np.datetime64("2018-11-20T09"))


def _nan_block(ds, names=metocean.STANDARD_VARIABLES):
    inside = ((ds["longitude"] >= BLOCK_LON.start) & (ds["longitude"] <= BLOCK_LON.stop)
              & (ds["latitude"] >= BLOCK_LAT.start) & (ds["latitude"] <= BLOCK_LAT.stop)
              & (ds["time"] >= BLOCK_TIME.start) & (ds["time"] <= BLOCK_TIME.stop))
    for name in names:
        ds[name] = ds[name].where(~inside)
    return ds


def _digests(folder):
    """SHA-256 of every file of the case's folder and of the shipped samples it reads (only
    those: other work may create files beside them)."""
    paths = [p for p in sorted(Path(folder).rglob("*")) if p.is_file()]
    paths += [MET, BATHY, CTV, SAMPLES / "horns_rev3_forecast.toml"]
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in paths}


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case, tmp_path, capsys, request):
    if getattr(case.make, "needs_results", False):
        argv = case.make(tmp_path, request.getfixturevalue("results_file"))
    else:
        argv = case.make(tmp_path)
    before = _digests(tmp_path)
    capsys.readouterr()
    code = cli.main(argv)
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == case.exit_code, err
    if case.exit_code == 2:
        assert err.startswith("owm-panel: error: ") and "\n" not in err, err
        assert re.search(case.message, err.removeprefix("owm-panel: error: ")), err
        assert "Traceback" not in captured.out + captured.err
    else:
        assert any(re.search(case.message, line) for line in err.splitlines()), err
    # nothing written, nothing changed
    if "--out" in argv:
        out = Path(argv[argv.index("--out") + 1])
        if case.exit_code == 2:
            assert not out.is_file()
        assert not list(out.parent.glob(".*.tmp")) if out.parent.is_dir() else True
    after = _digests(tmp_path)
    if case.exit_code == 0:
        out = Path(argv[argv.index("--out") + 1])
        assert after.pop(str(out)) and str(out) not in before
    assert after == before


def test_catalogue_size():
    """Issue 9 asks for at least 30 cases; every id is unique."""
    errors = [c for c in CASES if c.exit_code == 2]
    assert len(errors) >= 30 and len({c.id for c in CASES}) == len(CASES)


# --- the missing-data policy, end to end (docs/missing_data.md) -----------------------------
@pytest.fixture(scope="module")
def holed(tmp_path_factory):
    """The shipped forecast with no data (NaN, like land cells) on the Grådyb bar on 20 Nov
    05:00–09:00, and the scenario of 18–20 Nov on it."""
    tmp = tmp_path_factory.mktemp("holed")
    met_edit(_nan_block)(tmp / "met.nc")
    (tmp / "plan.toml").write_text(base_toml(metocean_path=tmp / "met.nc").replace(
        'end = "2018-11-19"', 'end = "2018-11-20"'))
    return tmp


UNKNOWN = np.array(["2018-11-20T06:00", "2018-11-20T07:00", "2018-11-20T08:00"],
                   dtype="datetime64[ns]")


def test_no_data_on_the_route_is_unknown_never_feasible(holed):
    trips = run(Scenario.from_toml(holed / "plan.toml"), window_grid=False).trips
    departure = trips["departure"].values
    # the trips with a step where every interpolation neighbour is NaN: inside the block's
    # grid nodes (0.02°: lon 8.20–8.34, lat 55.40–55.46) and its hours, found from the steps
    crossing = ((trips["lon"] >= 8.20) & (trips["lon"] <= 8.34)
                & (trips["lat"] >= 55.40) & (trips["lat"] <= 55.46)
                & (trips["time"] >= BLOCK_TIME.start)
                & (trips["time"] <= BLOCK_TIME.stop)).any("step")
    np.testing.assert_array_equal(departure[crossing.values], UNKNOWN)
    np.testing.assert_array_equal(departure[trips["unknown"].values], UNKNOWN)
    assert not (trips["feasible"] & trips["unknown"]).any()
    assert np.isnan(trips["msi_max_sail_out"].values[trips["unknown"].values]).all()
    assert (trips["unknown_phase"].values[trips["unknown"].values] == "sail-out").all()
    # with the shipped data the same three trips are feasible: no data did not become a no-go
    # either, it stayed unknown
    base = run(Scenario.from_toml(_plain_days(holed)), window_grid=False).trips
    assert base["feasible"].values[np.isin(base["departure"].values, UNKNOWN)].all()
    # the daily table counts them apart
    table = windows.daily_table(trips)
    row = table.loc["2018-11-20"]
    assert (row["departures"], row["feasible"], row["not_feasible"], row["unknown"]) == (7, 4, 0,
                                                                                          3)
    assert row["feasible_departures"] == "09:00 10:00 11:00 12:00"
    assert table["unknown"].sum() == 3
    # the threshold sweep too: shares of the 18 known trips, the 3 unknown reported apart
    maxima = compare.trip_maxima(trips)
    sweep = compare.threshold_sweep(maxima)
    assert (sweep.attrs["n_known"], sweep.attrs["n_unknown"]) == (18, 3)
    known = ~np.isin(departure, UNKNOWN)
    m_out = trips["msi_max_sail_out"].values[known]
    m_op = trips["bow_heave_max_operation"].values[known]
    for msi in (20.0, 50.0, 100.0):
        for bow in (0.2, 0.6, 1.0):
            count = int(((m_out <= msi) & (m_op <= bow)).sum())
            cell = sweep.sel(msi_limit=msi, bow_heave_limit=bow)
            assert int(cell["count"]) == count
            assert float(cell["success_rate"]) == pytest.approx(count / 18)
    monthly = compare.monthly_rates(maxima, msi_limit=25.0, bow_heave_limit=0.6,
                                    hs_sail_out_limit=9.0, hs_site_limit=9.0)
    assert (int(monthly["n_known"].sum()), int(monthly["n_unknown"].sum())) == (18, 3)
    # and the "why" names what is missing
    words = windows.explain(trips, UNKNOWN[0])
    assert words.startswith("unknown: no data in the sail-out at 06:") and "hs_sea" in words


def _plain_days(holed):
    path = holed / "plain.toml"
    path.write_text(base_toml().replace('end = "2018-11-19"', 'end = "2018-11-20"'))
    return path


def test_cli_run_table_counts_unknown_apart_and_the_grid_shows_no_data(holed, capsys):
    out = holed / "out" / "res.nc"
    assert cli.main(["run", str(holed / "plan.toml"), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr()
    line = next(x for x in text.out.splitlines() if x.startswith("2018-11-20"))
    assert line.split() == ["2018-11-20", "7", "4", "0", "3", "09:00", "10:00", "11:00", "12:00"]
    header = next(x for x in text.out.splitlines() if "departures" in x).split()
    assert header == ["departures", "feasible", "not_feasible", "unknown", "feasible_departures"]
    assert "3 of 21 trips unknown" in text.err
    trips, grid = load_results(out)
    assert trips["unknown"].dtype == bool and int(trips["unknown"].sum()) == 3
    # the Figure-10 grid: the transits leaving 06–08 h on the 20th have no known maximum
    cells = grid.sel(date=np.datetime64("2018-11-20", "ns"))
    assert np.isnan(cells["msi_max_out"].sel(hour=[6, 7, 8])).all()
    assert not cells["ok_msi_max_out"].sel(hour=[6, 7, 8]).any()
    assert cli.main(["windows", str(out)]) == 0
    rows = [x for x in capsys.readouterr().out.splitlines() if x.startswith("2018-11-20 ")]
    msi_out = rows[1].split(" ", 1)[1]  # second block: max MSI Port→Site
    hours = list(grid["hour"].values)
    assert [msi_out[hours.index(h)] for h in (6, 7, 8)] == ["?", "?", "?"]
    assert "?" not in msi_out[hours.index(9):]


def test_clamped_states_are_flagged_and_counted_in_the_run_summary(tmp_path, capsys):
    plan = tmp_path / "plan.toml"
    plan.write_text(base_toml().replace("21.0], [8.270, 55.435, 21.0]",
                                        "30.0], [8.270, 55.435, 30.0]"))
    out = tmp_path / "res.nc"
    assert cli.main(["run", str(plan), "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    trips, _ = load_results(out)
    at_sea = trips["phase"].values >= 0
    clamped = trips["rao_clamped"].values.astype(bool) & at_sea
    # 30 kn = 15.43 m/s over ground is above the table's 24 kn = 12.35 m/s on the fast legs
    with xr.open_dataset(CTV) as rao:
        top = float(rao["speed"].max())
    stw = trips["speed_through_water"].values
    fast = at_sea & (stw > top)
    # a current from astern faster than the vessel would give a speed through the water below
    # 0, clamped to the table's 0 as well (at the site the vessel holds station: 0, not out)
    outside = fast | (at_sea & (stw < 0))
    assert fast.sum() > 500 and (clamped >= outside).all()
    assert not (at_sea & (stw < 0) & (trips["phase"].values == 1)).any()
    match = re.search(rf"warning: (\d+) of (\d+) states at sea .* table 0.00–{top:.2f} m/s: "
                      r"(\d+) states", err)
    assert match, err
    assert (int(match[1]), int(match[2]), int(match[3])) == (clamped.sum(), at_sea.sum(),
                                                             outside.sum())


def test_daily_table_of_an_ensemble_counts_member_trips_apart():
    departure = np.array(["2018-11-18T06", "2018-11-18T07", "2018-11-19T06"], "datetime64[ns]")
    ev = xr.Dataset({"feasible": (("member", "trip"), [[True, False, True], [True, False, False]]),
                     "unknown": (("member", "trip"), [[False, True, False], [False, False, True]])},
                    coords={"departure": ("trip", departure)})
    table = windows.daily_table(ev)
    assert table.loc["2018-11-18"].tolist() == [2, 2, 2, 1, 1, "06:00"]
    assert table.loc["2018-11-19"].tolist() == [1, 2, 1, 0, 1, ""]  # unknown in one member
    assert list(table.columns) == ["departures", "members", "feasible", "not_feasible", "unknown",
                                   "feasible_departures"]


def test_cli_run_of_an_ensemble_prints_its_table(tmp_path, capsys):
    plan = tmp_path / "plan.toml"
    plan.write_text(base_toml().replace('end = "2018-11-19"', 'end = "2018-11-18"').replace(
        "[route]", "ensemble_members = 3\n\n[route]"))
    assert cli.main(["run", str(plan), "--quiet"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("2018-11-18"))
    departures, members, feasible, not_feasible, unknown = map(int, line.split()[1:6])
    assert (departures, members) == (7, 3) and feasible + not_feasible + unknown == 21


# --- where the results go: nothing is ever destroyed (issue 21) -----------------------------
def _copy_inputs(tmp):
    """The scenario with its metocean and bathymetry copied into the case's folder."""
    met, bathy = tmp / "met.nc", tmp / "bathy.nc"
    met.write_bytes(MET.read_bytes())
    bathy.write_bytes(BATHY.read_bytes())
    plan = tmp / "plan.toml"
    plan.write_text(base_toml(metocean_path=met, bathymetry_path=bathy).replace(
        'end = "2018-11-19"', 'end = "2018-11-18"'))
    return plan, met, bathy


def _out_symlink(tmp):
    plan, met, _ = _copy_inputs(tmp)
    (tmp / "link.nc").symlink_to(met)
    return ["run", str(plan), "--out", str(tmp / "link.nc"), "--quiet", "--overwrite"]


def _out_hardlink(tmp):
    plan, _, bathy = _copy_inputs(tmp)
    (tmp / "hard.nc").hardlink_to(bathy)
    return ["run", str(plan), "--out", str(tmp / "hard.nc"), "--quiet", "--overwrite"]


def _out_fifo(tmp):
    import os

    plan, *_ = _copy_inputs(tmp)
    os.mkfifo(tmp / "pipe.nc")  # as /dev/null for root: not a regular file
    return ["run", str(plan), "--out", str(tmp / "pipe.nc"), "--quiet", "--overwrite"]


def _foreign(tmp):
    (tmp / "notes.nc").write_text("a planner's notes\n")
    return tmp / "notes.nc"


def _out_foreign(tmp):
    plan, *_ = _copy_inputs(tmp)
    return ["run", str(plan), "--out", str(_foreign(tmp)), "--quiet", "--overwrite"]


def _out_existing_results(tmp, results):
    plan, *_ = _copy_inputs(tmp)
    (tmp / "res.nc").write_bytes(results.read_bytes())
    return ["run", str(plan), "--out", str(tmp / "res.nc"), "--quiet"]


_out_existing_results.needs_results = True


def _sample_over_foreign(tmp):
    (tmp / "samples").mkdir()
    (tmp / "samples" / "horns_rev3_forecast.nc").write_text("someone's data\n")
    return ["sample-data", "--out", str(tmp / "samples"), "--overwrite"]


OUT_CASES = [
    Case("out-is-the-scenario", lambda tmp: ["run", str(_copy_inputs(tmp)[0]), "--out",
                                             str(tmp / "plan.toml"), "--quiet", "--overwrite"],
         r"output file '.*plan.toml': is an input of the run \('.*plan.toml'\); expected a path "
         r"that is not one of its inputs$"),
    Case("out-is-a-metocean-input", lambda tmp: ["run", str(_copy_inputs(tmp)[0]), "--out",
                                                 str(tmp / "met.nc"), "--quiet", "--overwrite"],
         r"output file '.*met.nc': is an input of the run \('.*met.nc'\); expected a path "),
    Case("out-symlink-to-input", _out_symlink,
         r"output file '.*link.nc': is an input of the run \('.*met.nc'\); expected a path "),
    Case("out-hard-link-to-input", _out_hardlink,
         r"output file '.*hard.nc': is an input of the run \('.*bathy.nc'\); expected a path "),
    Case("out-not-a-regular-file", _out_fifo,
         r"output file '.*pipe.nc': is a named pipe; expected a regular file path$"),
    Case("out-is-not-owm-panel-results", _out_foreign,
         r"output file '.*notes.nc': exists and is not an owm_panel results file; expected a "
         r"new file path \(owm-panel replaces only its own results\)$"),
    Case("out-exists-without-overwrite", _out_existing_results,
         r"output file '.*res.nc': exists \(owm_panel results\); expected --overwrite to "
         r"replace it, or another path$"),
    Case("compare-out-is-the-scenario", lambda tmp: [
        "compare", str(_copy_inputs(tmp)[0]), "--out", str(tmp / "plan.toml"), "--quiet"],
         r"output file '.*plan.toml': is an input of the run"),
    Case("compare-out-is-not-owm-panel", lambda tmp: [
        "compare", str(_copy_inputs(tmp)[0]), "--out", str(_foreign(tmp)), "--quiet"],
         r"output file '.*notes.nc': exists and is not an owm_panel results file"),
    Case("sample-data-out-is-a-file", lambda tmp: [
        "sample-data", "--out", str(_copy_inputs(tmp)[0])],
         r"sample-data --out '.*plan.toml': is not a folder; expected a folder for the sample "
         r"files$"),
    Case("sample-data-over-a-foreign-file", _sample_over_foreign,
         r"sample-data --out '.*samples': 'horns_rev3_forecast.nc' exists and is not an "
         r"owm_panel sample file; expected a folder without it"),
]


@pytest.mark.parametrize("case", OUT_CASES, ids=[c.id for c in OUT_CASES])
def test_out_never_destroys_a_file(case, tmp_path, capsys, request):
    """Every writing command refuses an output that is an input, not a regular file, not its
    own results, or existing without --overwrite: one line, every file byte-identical."""
    argv = (case.make(tmp_path, request.getfixturevalue("results_file"))
            if getattr(case.make, "needs_results", False) else case.make(tmp_path))
    before = _digests(tmp_path)
    listing = sorted(p.name for p in tmp_path.rglob("*"))
    capsys.readouterr()
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.startswith("owm-panel: error: ") and "\n" not in err, err
    assert re.search(case.message, err.removeprefix("owm-panel: error: ")), err
    assert "Traceback" not in captured.out + captured.err
    assert sorted(p.name for p in tmp_path.rglob("*")) == listing  # no file, lock, temporary
    assert _digests(tmp_path) == before


def test_out_trailing_slash_is_a_folder_and_files_get_the_umask(tmp_path, capsys):
    """``--out newdir/`` writes newdir/<scenario>.nc; the file has mode 0666 less the umask;
    a second run there needs --overwrite, which replaces it."""
    import os
    import stat

    plan, *_ = _copy_inputs(tmp_path)
    old = os.umask(0o027)
    try:
        assert cli.main(["run", str(plan), "--out", f"{tmp_path / 'newdir'}/", "--quiet"]) == 0
    finally:
        os.umask(old)
    out = tmp_path / "newdir" / "plan.nc"
    assert f"results written to {out}" in capsys.readouterr().out
    assert stat.S_IMODE(out.stat().st_mode) == 0o640
    assert cli.main(["run", str(plan), "--out", f"{tmp_path / 'newdir'}/", "--quiet"]) == 2
    assert "expected --overwrite to replace it" in capsys.readouterr().err
    assert cli.main(["run", str(plan), "--out", f"{tmp_path / 'newdir'}/", "--quiet",
                     "--overwrite"]) == 0
    assert sorted(p.name for p in (tmp_path / "newdir").iterdir()) == ["plan.nc"]


def test_an_ensemble_without_member_numbers_runs_as_an_ensemble(tmp_path, capsys):
    """A ``member`` dimension stored without its coordinate (issue 21: a traceback-like
    'truncated or corrupted file?' before): members numbered 0, 1, … and run, each member
    the deterministic run of its copy of the data."""
    with xr.open_dataset(MET) as ds:
        det = ds.load()
    xr.concat([det, det], dim="member").to_netcdf(tmp_path / "ens.nc")
    assert "member" not in xr.open_dataset(tmp_path / "ens.nc").variables
    met = metocean.open_metocean(tmp_path / "ens.nc")
    assert list(met["member"].values) == [0, 1]
    (tmp_path / "plan.toml").write_text(base_toml(metocean_path=tmp_path / "ens.nc").replace(
        'end = "2018-11-19"', 'end = "2018-11-18"'))
    assert cli.main(["run", str(tmp_path / "plan.toml"), "--out", str(tmp_path / "r.nc"),
                     "--quiet"]) == 0
    trips, _ = load_results(tmp_path / "r.nc")
    (tmp_path / "det").mkdir()
    one = run(Scenario.from_toml(_plain(tmp_path / "det"))).trips
    for m in (0, 1):
        np.testing.assert_array_equal(trips["feasible"].sel(member=m).values,
                                      one["feasible"].values)


def test_memory_estimate_bounds_the_measured_peak(tmp_path):
    """The estimate is at or above the peak resident memory of the run it describes, within
    a factor 1.5 (a plain run at a 1 s step: its per-step results dominate)."""
    import subprocess
    import sys

    from owm_panel import sizing

    plan = _plain(tmp_path)
    plan.write_text(plan.read_text().replace("time_step_s = 60.0", "time_step_s = 1.0"))
    est = sizing.estimate(Scenario.from_toml(plan))
    # the child's own high-water mark (VmHWM: reset by exec, unlike ru_maxrss, which keeps
    # the size of the pytest process it was forked from)
    code = ("import atexit, sys; atexit.register(lambda: print(open('/proc/self/status').read()"
            ".split('VmHWM:')[1].split()[0], file=sys.stderr)); from owm_panel.cli import main;"
            " sys.exit(main(sys.argv[1:]))")
    done = subprocess.run([sys.executable, "-c", code, "run", str(plan), "--out",
                           str(tmp_path / "r.nc"), "--quiet"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    peak = int(done.stderr.split()[-1]) * 1024
    size = (tmp_path / "r.nc").stat().st_size
    assert peak <= est.peak_bytes <= 1.5 * peak, (est.peak_bytes, peak)
    assert 0.8 * size <= est.output_bytes <= 1.25 * size, (est.output_bytes, size)


def test_memory_estimate_of_the_runs_the_issue_saw_grow():
    """Issue 21 measured, with no warning: a plain run of the 6-month hindcast at a 1 s step
    over 8 GB after 24 s (still growing), 200 ensemble members on two days 7–8 GB. The
    estimates are at least those figures, and above the default limit on a machine with
    less free memory."""
    from owm_panel import sizing

    hindcast = Scenario.from_toml(SAMPLES / "horns_rev3_hindcast.toml")
    hindcast.time_step_s = 1.0
    assert sizing.estimate(hindcast).peak_bytes > 8 * 2**30
    with pytest.raises(InputError, match=r"would need about \d+.\d GB of memory \(1,274 trips × "
                                        r"32,401 steps at once\)"):
        sizing.check_memory(hindcast, limit_bytes=8 * 2**30)
    ensemble = Scenario.from_toml(SAMPLES / "horns_rev3_forecast.toml")
    ensemble.end = ensemble.start + dt.timedelta(days=1)  # two days
    ensemble.ensemble_members = 200
    assert 7 * 2**30 <= sizing.estimate(ensemble).peak_bytes <= 9 * 2**30
