"""A user's own data through the CLI: the scenario keys ``[data] fill`` and ``[data] depth``,
files written back and opened again, and ``owm-panel new`` → run → compare → windows."""

import contextlib
import io
import tomllib

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from conftest import PROJECT, SHARED_DATA
from rao_fixtures import write_analytic_rao
from test_scenario import TOML
from test_trips import flat_bathymetry, point_series

from owm_panel import cli, compare, metocean, runs
from owm_panel.errors import DataFileError, RouteError, ScenarioError
from owm_panel.scenario import Scenario, load_results, run
from owm_panel.scenario.seaway import route_over_water

NORA3 = SHARED_DATA / "metocean" / "NORA3_wind_wave_lon1.32_lat53.324_20221001_20221231.csv"


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("own")
    met = point_series(hs_sea=0.8, tp_sea=4.0, dir_sea=45.0, hs_swell=0.4, tp_swell=9.0,
                       dir_swell=330.0, start="2018-11-18", end="2018-11-22")
    met.to_netcdf(tmp / "met.nc")
    # the same series without water level and currents, as NORA3 or a buoy gives it
    met.drop_vars(["water_level", "current_speed", "current_dir"]).to_netcdf(tmp / "waves.nc")
    flat_bathymetry(20.0).to_netcdf(tmp / "bathy.nc")
    write_analytic_rao(tmp / "vessel.nc")
    (tmp / "plan.toml").write_text(TOML)
    return tmp


def _plan(folder, name, old, new):
    text = TOML.replace(old, new)
    assert text != TOML
    (folder / name).write_text(text)
    return folder / name


def test_constant_depth_is_the_flat_bathymetry(folder):
    # data.depth = 20 m gives the trips a flat 20 m bathymetry grid gives, and says so
    grid = run(Scenario.from_toml(folder / "plan.toml"), window_grid=False).trips
    plan = _plan(folder, "depth.toml", 'bathymetry = "bathy.nc"', "depth = 20.0")
    res = run(Scenario.from_toml(plan), window_grid=False).trips
    at_sea = res["phase"].values >= 0
    assert np.all(res["depth"].values[at_sea] == 20.0)  # exact: no interpolation round-off
    np.testing.assert_allclose(res["msi"].values, grid["msi"].values, rtol=1e-9)
    np.testing.assert_array_equal(res["feasible"].values, grid["feasible"].values)
    assert "depth = 20 m everywhere (data.depth" in res.attrs["filled"]
    assert "filled" not in grid.attrs  # complete data: nothing assumed, no attribute


def test_depth_and_bathymetry_both_given_is_one_line_error(folder, capsys):
    plan = _plan(folder, "both.toml", 'bathymetry = "bathy.nc"',
                 'bathymetry = "bathy.nc"\ndepth = 20.0')
    before = plan.read_text()
    out = folder / "both.nc"
    assert cli.main(["run", str(plan), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "'data.depth' = 20 m and data.bathymetry = 'bathy.nc' are both given" in err
    assert not out.exists() and plan.read_text() == before


def test_no_depth_at_all_names_both_keys(folder):
    plan = _plan(folder, "none.toml", 'bathymetry = "bathy.nc"\n', "")
    with pytest.raises(ScenarioError, match=r"'data.bathymetry' is empty; expected a "
                                            r"bathymetry file path, or data.depth"):
        Scenario.from_toml(plan)


def test_fill_key_runs_a_file_without_water_level_and_currents(folder, capsys):
    bare = _plan(folder, "bare.toml", 'metocean = ["met.nc"]', 'metocean = ["waves.nc"]')
    # the error names the scenario key that gets through (obstacle 2 of the issue)
    assert cli.main(["run", str(bare)]) == 2
    err = capsys.readouterr().err
    assert "[data] fill = { water_level = value }" in err
    plan = _plan(folder, "fill.toml", 'metocean = ["met.nc"]',
                 'metocean = ["waves.nc"]\nfill = { water_level = 0.0, current_speed = 0.0 }')
    sc = Scenario.from_toml(plan)
    assert sc.fill == {"water_level": 0.0, "current_speed": 0.0}
    filled = run(sc, window_grid=False).trips
    full = run(Scenario.from_toml(folder / "plan.toml"), window_grid=False).trips
    # the same zeros the complete file holds: the same trips
    np.testing.assert_array_equal(filled["msi"].values, full["msi"].values)
    assert filled.attrs["filled"] == ("water_level = 0.0; current_speed = 0.0; "
                                      "current_dir = 0.0")
    # saved and read again, the key survives (a [data.fill] table)
    again = Scenario.from_dict(tomllib.loads(sc.to_toml()), base_dir=folder)
    assert again.fill == sc.fill and again.depth is None


@pytest.mark.parametrize(("value", "words"), [
    ("{ water_levle = 0.0 }", "'data.fill.water_levle' is not a metocean variable"),
    ("{ current_speed = -1.0 }", "'data.fill.current_speed' = -1.0; expected a value ≥ 0"),
    ("{ water_level = 'low' }", "'data.fill.water_level' = 'low'; expected a finite number"),
    ("0.0", "'data.fill' = 0.0; expected a table"),
])
def test_bad_fill_is_named(folder, value, words):
    plan = _plan(folder, "badfill.toml", 'metocean = ["met.nc"]',
                 f'metocean = ["met.nc"]\nfill = {value}')
    with pytest.raises(ScenarioError, match=words.replace("{", r"\{").replace("(", r"\(")):
        Scenario.from_toml(plan)


def test_negative_depth_is_refused(folder):
    plan = _plan(folder, "neg.toml", 'bathymetry = "bathy.nc"', "depth = -3.0")
    with pytest.raises(ScenarioError, match=r"'data.depth' = -3.0; expected a number in "
                                            r"\(0, 10000\]"):
        Scenario.from_toml(plan)


# --- files round-trip (obstacle 3) ---------------------------------------------------------

@pytest.fixture(scope="module")
def nora3():
    return metocean.open_metocean(NORA3, fill={"water_level": 0.0, "current_speed": 0.0})


@pytest.mark.parametrize("how", ["write_metocean", "to_netcdf"])
def test_opened_file_written_back_opens_again(nora3, tmp_path, how):
    path = tmp_path / "nora3_standard.nc"
    if how == "write_metocean":
        metocean.write_metocean(nora3, path)
    else:  # plain xarray, as docs/conventions.md describes: no schema attribute needed
        nora3.to_netcdf(path)
        with xr.open_dataset(path) as raw:
            assert "owm_panel_schema" not in raw.attrs
    again = metocean.open_metocean(path)
    for var in metocean.STANDARD_VARIABLES:
        np.testing.assert_array_equal(again[var].values, nora3[var].values, err_msg=var)
    np.testing.assert_array_equal(again["time"].values, nora3["time"].values)
    assert again.attrs["point_longitude"] == nora3.attrs["point_longitude"]


def test_gridded_file_written_with_to_netcdf_opens_again(tmp_path):
    cmems = metocean.open_metocean(SHARED_DATA / "metocean" / "CMEMS_DutchCoast_2017-10-28.nc",
                                   fill={"water_level": 0.0, "current_speed": 0.0,
                                         "wind_speed": 0.0})
    cmems.to_netcdf(tmp_path / "grid.nc")
    again = metocean.open_metocean(tmp_path / "grid.nc")
    xr.testing.assert_equal(again[list(metocean.STANDARD_VARIABLES)],
                            cmems[list(metocean.STANDARD_VARIABLES)])


def test_waves_only_standard_file_takes_fill(nora3, tmp_path):
    # a group entirely absent is not an error of the file: fill gives it, as for any source
    path = tmp_path / "waves.nc"
    nora3.drop_vars(["water_level", "current_speed", "current_dir"]).to_netcdf(path)
    with pytest.raises(DataFileError, match=r"none gives water_level"):
        metocean.open_metocean(path)
    again = metocean.open_metocean(path, fill={"water_level": 0.0, "current_speed": 0.0})
    np.testing.assert_array_equal(again["hs_sea"].values, nora3["hs_sea"].values)


@pytest.mark.parametrize(("drop", "words"), [
    ("tp_swell", "has waves variables (hs_sea, tp_sea, dir_sea, hs_swell, dir_swell) but no "
                 "'tp_swell'; expected the whole group"),
    ("current_dir", "has currents variables (current_speed) but no 'current_dir'"),
])
def test_schema_check_names_what_is_really_missing(nora3, tmp_path, drop, words):
    path = tmp_path / "partial.nc"
    nora3.drop_vars(drop).to_netcdf(path)
    with pytest.raises(DataFileError, match=r"metocean file 'partial.nc': "
                                            + words.replace("(", r"\(").replace(")", r"\)")):
        metocean.open_metocean(path)


# --- owm-panel new → run → compare → windows, from the CLI alone ---------------------------

PORT, SITE = "0.850,52.973", "1.380,53.270"  # Wells-next-the-Sea → Dudgeon (NORA3 sample)


@pytest.fixture(scope="module")
def cli_path(tmp_path_factory):
    """The whole CLI path on the shipped NORA3 sample, each command's exit code and output."""
    tmp = tmp_path_factory.mktemp("cli")
    plan, res, cmp = tmp / "plan.toml", tmp / "res.nc", tmp / "cmp.nc"
    out = {}
    for name, argv in (
            ("new", ["new", str(plan), "--metocean", str(NORA3), "--port", PORT,
                     "--site", SITE, "--depth", "20"]),
            ("run", ["run", str(plan), "--out", str(res), "--quiet"]),
            ("compare", ["compare", str(plan), "--out", str(cmp), "--quiet"]),
            ("windows", ["windows", str(res)])):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            out[name] = (cli.main(argv), buf.getvalue())
    return tmp, out


def test_new_writes_an_annotated_plan_that_runs_unedited(cli_path):
    tmp, out = cli_path
    assert [code for code, _ in out.values()] == [0, 0, 0, 0]
    text = (tmp / "plan.toml").read_text()
    # every choice explicit, the fills with why
    assert "fill = { water_level = 0.0, current_speed = 0.0 }" in text
    assert "# water_level = 0: no water level in the file" in text
    assert "depth = 20.0" in text and 'start = "2022-10-01"' in text
    assert 'end = "2022-12-31"' in text and "# seed Table 2" in text
    sc = Scenario.from_toml(tmp / "plan.toml")
    assert sc.departure_hours == [6, 7, 8, 9, 10, 11, 12] and sc.working_hours == (6.0, 20.0)
    assert "nora3, point 1.3358 °E, 53.3249 °N" in out["new"][1]
    # 92 days × 7 departures, every one judged (the fills leave nothing unknown)
    assert "644 trips" in out["run"][1]
    assert "644 trips with known states, 0 unknown" in out["compare"][1]
    assert "Bow heave at the site [m], limit 0.60 m" in out["windows"][1]
    # its columns are the plan's departure hours 6–12, not the working day's 6–20
    assert "\n           0000111\n           6789012\n" in out["windows"][1]
    assert "Columns: the departure hours 06:00–12:00 UTC" in out["windows"][1]


def test_calm_and_rough_days_of_the_sample(cli_path):
    # independent of the code: the NORA3 CSV read with pandas, total Hs over the working day
    tmp, _ = cli_path
    table = pd.read_csv(NORA3, comment="#", index_col=0, parse_dates=True)
    hs = table["hs"][(table.index.hour >= 6) & (table.index.hour <= 21)]
    daily = hs.groupby(hs.index.date).max()
    res = load_results(tmp / "res.nc")[0]
    feasible = pd.Series(res["feasible"].values.astype(bool),
                         index=pd.DatetimeIndex(res["departure"].values).date)
    per_day = feasible.groupby(level=0).sum()
    assert per_day[daily.idxmin()] == 7  # the calmest day: every departure goes
    assert per_day[daily.idxmax()] == 0  # the roughest: none
    assert daily.max() > 3.0 > 0.6 > daily.min()


def test_new_never_replaces_a_file_unless_asked(cli_path, capsys):
    tmp, _ = cli_path
    plan = tmp / "plan.toml"
    before = plan.read_text()
    argv = ["new", str(plan), "--metocean", str(NORA3), "--port", PORT, "--site", SITE,
            "--depth", "30"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"owm-panel: error: scenario file '{plan}' exists; expected a new file "
                   "name (or --overwrite to replace it)")
    assert plan.read_text() == before
    assert cli.main([*argv, "--overwrite"]) == 0
    assert "depth = 30.0" in plan.read_text()
    (tmp / "plan.toml").write_text(before)


# --- the route over water of `new` ---------------------------------------------------------

def _land_polygons():
    import json

    import shapely

    gj = json.loads((PROJECT / "sample_data" / "coastline.geojson").read_text())
    return shapely.union_all([shapely.geometry.shape(f["geometry"]) for f in gj["features"]])


def test_route_around_land_stays_off_the_shipped_coastline():
    import shapely

    # Esbjerg harbour → Horns Rev 3: Fanø and Skallingen lie across the straight line
    port, site = (8.45, 55.47), (7.744, 55.65)
    land = _land_polygons()
    assert shapely.LineString([port, site]).intersects(land)
    points, info = route_over_water(port, site)
    assert not info["straight"] and points[0] == port and points[-1] == site
    legs = shapely.LineString(points[1:] if info["harbour_leg_km"] else points)
    # the coastline polygons (traced through the mask's cell centres) shrunk by a quarter
    # cell: what the route may touch is the mask's cell edges, never land inside
    assert not legs.intersects(land.buffer(-1.0 / 480.0))
    straight = shapely.LineString([port, site]).length
    assert straight < legs.length < 1.3 * straight  # around the islands, not a detour


def test_route_is_straight_when_clear():
    points, info = route_over_water((7.9, 55.5), (7.744, 55.65))
    assert points == [(7.9, 55.5), (7.744, 55.65)] and info["straight"]


@pytest.mark.parametrize(("port", "site", "words"), [
    ((8.45, 55.47), (8.9, 55.6), r"the site \(8.9, 55.6\) is on land"),
    # North Sea → Kattegat: the way round Skagen lies beyond the searched region
    ((8.0, 56.0), (11.0, 56.5), r"leg from \(8, 56\) to \(11, 56.5\) crosses land at "
                                r"\(8.1174° E, 56.0212° N\)"),
])
def test_route_errors_name_the_leg(port, site, words):
    with pytest.raises(RouteError, match=words):
        route_over_water(port, site)


# --- a point series in shallow water (obstacle 4) ------------------------------------------

def test_depth_limited_hs_keeps_the_split_and_caps_the_total():
    hs_sea, hs_swell, depth = np.array([2.4, 0.3, 1.0]), np.array([1.0, 0.2, 1.0]), np.array(
        [2.5, 2.5, np.nan])
    sea, swell, hit = metocean.depth_limited_hs(hs_sea, hs_swell, depth)
    # 2.6 m total in 2.5 m of water: capped at 0.78 × 2.5 = 1.95 m (McCowan), split kept
    assert hit.tolist() == [True, False, False]
    assert np.hypot(sea[0], swell[0]) == pytest.approx(1.95, rel=1e-12)
    assert sea[0] / swell[0] == pytest.approx(2.4, rel=1e-12)
    assert (sea[1:].tolist(), swell[1:].tolist()) == ([0.3, 1.0], [0.2, 1.0])  # unknown depth


@pytest.fixture(scope="module")
def shallow(tmp_path_factory):
    """A 2.6 m point series sailed out through a 2.5 m channel (east of 8.35° E)."""
    tmp = tmp_path_factory.mktemp("shallow")
    point_series(hs_sea=2.4, tp_sea=6.0, dir_sea=45.0, hs_swell=1.0, tp_swell=9.0,
                 dir_swell=330.0, start="2018-11-18", end="2018-11-22").to_netcdf(tmp / "met.nc")
    bathy = flat_bathymetry(20.0)
    bathy["elevation"] = bathy["elevation"].where(bathy["longitude"] < 8.35, -2.5)
    bathy.to_netcdf(tmp / "bathy.nc")
    write_analytic_rao(tmp / "vessel.nc")
    (tmp / "plan.toml").write_text(TOML.replace('name = "direct"', 'name = "cached"'))
    return tmp


def test_point_series_is_limited_in_the_channel_and_warned(shallow, capsys):
    assert cli.main(["run", str(shallow / "plan.toml"), "--out", str(shallow / "r.nc"),
                     "--quiet"]) == 0
    err = capsys.readouterr().err
    trips = load_results(shallow / "r.nc")[0]
    phase, lon = trips["phase"].values, trips["lon"].values
    at_sea = phase >= 0
    # the steps the channel holds, from the track alone (bilinear depth < 20 m near its edge)
    depth = trips["depth"].values
    expected = at_sea & (0.78 * depth < np.hypot(2.4, 1.0))
    assert np.array_equal(trips["depth_limited"].values.astype(bool), expected)
    hs = trips["hs"].values
    np.testing.assert_allclose(hs[expected], 0.78 * depth[expected], rtol=1e-12)
    np.testing.assert_allclose(hs[at_sea & ~expected], np.hypot(2.4, 1.0), rtol=1e-12)
    assert np.all(lon[expected] > 8.33)  # only in (and at the edge of) the channel
    counts = [int((expected & (phase == c)).sum()) for c in (0, 1, 2)]
    assert counts[0] > 0 and counts[1] == 0 and counts[2] > 0
    assert (f"{int(expected.sum())} of {int(at_sea.sum())} states at sea had Hs limited by the "
            f"depth, Hs ≤ 0.78·h (waves of the data in shallower water; depth_limited): sail-out "
            f"{counts[0]}, operation 0, sail-in {counts[2]}; first at") in err


def test_a_coarse_grid_is_depth_limited_where_the_route_is_shallow(shallow):
    # a grid cell holding offshore waves (2.6 m) sampled in the 2.5 m channel is capped like a
    # point series; 20 m of water west of the channel carries them unchanged
    met = point_series(hs_sea=2.4, hs_swell=1.0).expand_dims(latitude=[55.0, 56.0],
                                                             longitude=[7.0, 9.0])
    met = met.transpose("time", "latitude", "longitude")
    bathy = metocean.open_bathymetry(shallow / "bathy.nc")
    got = metocean.sample(met, met["time"].values[:2], [8.4, 8.0], [55.48, 55.48],
                          bathymetry=bathy)
    assert got["depth_limited"].tolist() == [True, False]
    total = np.hypot(got["hs_sea"], got["hs_swell"])
    assert total[0] == pytest.approx(0.78 * got["depth"][0], rel=1e-12)
    assert got["hs_sea"][0] / got["hs_swell"][0] == pytest.approx(2.4, rel=1e-12)
    assert (got["hs_sea"][1], got["hs_swell"][1]) == pytest.approx((2.4, 1.0), rel=1e-12)


# --- farms all the way through (obstacle 6) ------------------------------------------------

LAYOUT = SHARED_DATA / "geo" / "wombat_dudgeon_array_layout.csv"
FARM_SITES = ["DAE_A1", "DCK_T5", "DFF_T1"]  # the farm's west, south-east and north corners


def _cli(argv):
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = cli.main(argv)
    return code, buf.getvalue()


@pytest.fixture(scope="module")
def farm(tmp_path_factory):
    """Three Dudgeon turbines, October 2022 of the NORA3 sample: compare and run (windows)."""
    tmp = tmp_path_factory.mktemp("farm")
    plan = tmp / "farm.toml"
    code, out = _cli(["new", str(plan), "--metocean", str(NORA3), "--port", PORT,
                      "--site", "1.378767,53.2648", "--depth", "20", "--farm", str(LAYOUT)])
    assert code == 0, out
    text = plan.read_text().replace('end = "2022-12-31"', 'end = "2022-10-31"')
    plan.write_text(text + f"sites = {FARM_SITES!r}\n".replace("'", '"'))
    # each turbine as a single-site plan of its own (the common route + its in-farm leg)
    one = dict(runs.site_scenarios(Scenario.from_toml(plan)))
    results = {"compare": _cli(["compare", str(plan), "--out", str(tmp / "cmp.nc"), "--quiet"]),
               "run": _cli(["run", str(plan), "--out", str(tmp / "res.nc"), "--quiet"])}
    return tmp, plan, one, results


def test_farm_compare_pools_sites_and_matches_each_single_site(farm):
    tmp, _, one, results = farm
    code, out = results["compare"]
    assert code == 0, out
    assert "farm of 3 sites × 217 departures; farm-wide figures pool every (site, departure)" in out
    assert "651 trips with known states, 0 unknown" in out
    saved = xr.open_dataset(tmp / "cmp.nc")
    sites = xr.open_dataset(tmp / "cmp.nc", group="sites")
    assert list(saved["site"].values) == FARM_SITES
    rates = []
    for name, sc in one.items():
        alone = compare.trip_maxima(run(sc, window_grid=False).trips)
        cal = compare.calibrate(alone, msi_limits=[25.0], bow_limits=[0.6])
        # per site: what that turbine's own single-site plan gives
        assert sites["hs_sail_out_limit"].sel(site=name).item() == cal["hs_sail_out_limit"].item()
        assert sites["success_rate_motion"].sel(site=name).item() == pytest.approx(
            cal["success_rate_motion"].item(), abs=0)
        rates.append(cal["success_rate_motion"].item())
    # farm-wide: every (site, departure) one trip, so the share is the mean of the sites'
    pooled = compare.calibrate(saved, msi_limits=[25.0], bow_limits=[0.6])
    assert pooled.attrs["n_known"] == 651
    assert pooled["success_rate_motion"].item() == pytest.approx(np.mean(rates), rel=1e-12)


def test_calibrate_on_a_reopened_compare_file(cli_path):
    tmp, _ = cli_path
    reopened = xr.open_dataset(tmp / "cmp.nc")  # flags stored as int8
    assert reopened["unknown_sail_out"].dtype == np.int8
    again = compare.calibrate(reopened)
    stored = xr.open_dataset(tmp / "cmp.nc", group="calibration")
    xr.testing.assert_allclose(again[list(stored.data_vars)], stored, rtol=0, atol=0)
    assert again.attrs["n_known"] == stored.attrs["n_known"] == 644


def _cells(text, block):
    """The cells of one titled block of `owm-panel windows` text: {date: row}."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(block))
    rows = {}
    for line in lines[start + 3:]:
        if not line.strip() or not line[:4].isdigit():
            break
        rows[line[:10]] = line[11:]
    return rows


def test_farm_windows_count_the_turbines_each_site_grid_allows(farm):
    tmp, _, _, results = farm
    assert results["run"][0] == 0, results["run"][1]
    code, whole = _cli(["windows", str(tmp / "res.nc")])
    assert code == 0 and whole.startswith("Farm of 3 sites")
    farm_cells = _cells(whole, "Farm of 3 sites")
    ok = []
    for name in FARM_SITES:
        code, text = _cli(["windows", str(tmp / "res.nc"), "--site", name])
        assert code == 0
        blocks = [_cells(text, b) for b in ("Bow heave at the site", "Max MSI Port→Site",
                                             "Max MSI Site→Port")]
        ok.append({d: [all(b[d][h] in "+." for b in blocks) for h in range(len(blocks[0][d]))]
                   for d in blocks[0]})
    assert len(farm_cells) == 31
    for d, row in farm_cells.items():
        for h, c in enumerate(row):
            n = sum(site[d][h] for site in ok)
            assert c in ({3: "#=", 0: "Xx"}.get(n, "+.")), (d, h, c, n)


def test_windows_site_of_a_single_site_result_is_named(cli_path, capsys):
    tmp, _ = cli_path
    assert cli.main(["windows", str(tmp / "res.nc"), "--site", "DAE_A1"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"owm-panel: error: windows --site 'DAE_A1': results file '{tmp / 'res.nc'}' has no "
        "site dimension; expected one of its sites")


@pytest.mark.parametrize(("extra", "words"), [
    (["--metocean", "nowhere.csv", "--site", SITE, "--depth", "20"],
     "metocean file 'nowhere.csv' does not exist"),
    (["--metocean", str(NORA3), "--site", "1.0,52.8", "--depth", "20"],
     "new: route port → site: the site (1, 52.8) is on land in the NOAA GLOBE 30″ land mask"),
    (["--metocean", str(NORA3), "--site", SITE, "--depth", "0"],
     "--depth = 0; expected a still-water depth in (0, 10000] m"),
])
def test_new_bad_inputs_write_nothing(tmp_path, capsys, extra, words):
    plan = tmp_path / "plan.toml"
    assert cli.main(["new", str(plan), "--port", PORT, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert list(tmp_path.iterdir()) == []
