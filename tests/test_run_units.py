"""Long runs of a farm in units of (chunk of days × group of sites) (issues 21 and 22): the
memory of a unit does not grow with the farm, and the results file is the same whatever the
group size, resumed or on a cluster."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from owm_panel import runs, sizing
from owm_panel.runs import units
from owm_panel.scenario import Scenario, load_results

DATA = Path(__file__).resolve().parent / "data"
METOCEAN = DATA / "metocean" / "NORA3_wind_wave_lon1.32_lat53.324_20221001_20221231.csv"
LAYOUT = DATA / "geo" / "wombat_dudgeon_array_layout.csv"
VESSEL = Path(__file__).resolve().parents[1] / "sample_data" / "demo_ctv.nc"
SITES = ["DAE_A1", "DAD_A2", "DAC_A3", "DAB_A4", "DAA_A5"]


def farm_text(*, vessels: list[str], sites: list[str] | None, end: str,
              hours=(7, 10), at_sea_h=6.0) -> str:
    """A farm on the shipped NORA3 point series (constant depth), from 2022-10-01 to ``end``,
    departures at ``hours``, at most ``at_sea_h`` at sea."""
    chosen = f"sites = {sites!r}" if sites else ""
    return f"""
name = "Dudgeon units"
[data]
metocean = ["{METOCEAN.as_posix()}"]
depth = 20.0
vessels = {vessels!r}
fill = {{ water_level = 0.0, current_speed = 0.0 }}
[route]
out = [[1.20, 53.20, 21.0], [1.37877, 53.2648, 0.0]]
back_speed_kn = 21.0
[farm]
layout = "{LAYOUT.as_posix()}"
{chosen}
[schedule]
start = "2022-10-01"
end = "{end}"
departure_hours = {list(hours)}
operation_hours = 3.0
max_time_at_sea_hours = {at_sea_h}
[engine]
name = "cached"
"""


@pytest.fixture(scope="module")
def farm(tmp_path_factory):
    """Five turbines served by two vessels over two days, run in chunks of one day with every
    site in one unit (as before units of sites existed): the reference."""
    folder = tmp_path_factory.mktemp("farm")
    shutil.copy(VESSEL, folder / "second.nc")
    path = folder / "farm.toml"
    path.write_text(farm_text(vessels=[VESSEL.as_posix(), "second.nc"], sites=SITES,
                              end="2022-10-02"))
    sc = Scenario.from_toml(path)
    jobs = units.unit_jobs(sc, 1)
    assert [j.sites for j in jobs] == [(0, 5), (0, 5)]  # the default budget: one unit a day
    return sc, runs.run_chunked(sc, out=folder / "reference.nc", chunk_days=1)


def budget_for(sc: Scenario, sites: int, chunk_days: int) -> int:
    """A unit budget that fits the per-step results of ``sites`` sites (both vessels)."""
    return sites * sizing.site_bytes(sc, chunk_days, n_vessels=2)


def assert_same_results(a: Path, b: Path) -> None:
    ta, ga = load_results(a)
    tb, gb = load_results(b)
    xr.testing.assert_identical(ta, tb)
    xr.testing.assert_identical(ga, gb)


@pytest.mark.parametrize(("fit", "groups"), [(1, [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]),
                                             (2, [(0, 2), (2, 4), (4, 5)])])
def test_farm_results_the_same_whatever_the_site_group(farm, tmp_path, monkeypatch, fit,
                                                       groups):
    """Units of one site, or of two (the last of one), for every day: the same file as all
    five sites in one unit, every variable and the window grid (sites' positions too)."""
    sc, reference = farm
    monkeypatch.setattr(sizing, "UNIT_BYTES", budget_for(sc, fit, 1))
    jobs = units.unit_jobs(sc, 1)
    assert [j.sites for j in jobs] == groups * 2
    assert [j.trip_offset for j in jobs] == [0] * len(groups) + [2] * len(groups)
    out = runs.run_chunked(sc, out=tmp_path / "units.nc", chunk_days=1)
    assert_same_results(reference, out)
    trips, _ = load_results(out)
    assert trips["msi"].dims == ("vessel", "site", "trip", "step")
    assert list(trips["site"].values) == SITES
    # stored in netCDF chunks of one unit's sites and one day's trips: written whole, once
    import netCDF4

    with netCDF4.Dataset(out) as nc:
        assert nc["msi"].chunking()[:3] == [2, groups[0][1], 2]
    assert not (tmp_path / ".units.nc.parts").exists()


def test_units_of_a_farm_resume_and_run_on_a_cluster(farm, tmp_path, monkeypatch):
    """Units of two sites: interrupted after three units (the file not yet begun: the first
    day's units are not all done) then resumed, and on a cluster of two workers whose units
    complete in any order: the reference file each time; the trips-only run keeps the
    reference's per-trip variables."""
    from distributed import Client

    sc, reference = farm
    monkeypatch.setattr(sizing, "UNIT_BYTES", budget_for(sc, 2, 1))
    out = tmp_path / "resumed.nc"

    def stop_after_three(done, total):
        assert total == 6
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        runs.run_chunked(sc, out=out, chunk_days=1, progress=stop_after_three)
    parts = tmp_path / ".resumed.nc.parts"
    assert len(list(parts.glob("chunk-*.nc"))) == 3 and not out.exists()
    seen = []
    runs.run_chunked(sc, out=out, chunk_days=1, resume=True,
                     progress=lambda done, total: seen.append(done))
    assert seen == [3, 4, 5, 6]
    assert_same_results(reference, out)

    with runs.local_cluster(2) as cluster, Client(cluster) as client:
        on_cluster = runs.run_chunked(sc, out=tmp_path / "dask.nc", chunk_days=1,
                                      client=client)
    assert_same_results(reference, on_cluster)

    trips_only = runs.run_chunked(sc, out=tmp_path / "trips.nc", chunk_days=2,
                                  keep_steps=False)
    ref_trips, ref_grid = load_results(reference)
    got, grid = load_results(trips_only)
    xr.testing.assert_identical(ref_trips.drop_dims("step"), got)
    xr.testing.assert_identical(ref_grid, grid)


def test_unit_size_does_not_grow_with_the_farm(tmp_path):
    """A month of per-step results (7 departures a day, up to 9 h at sea: the Dudgeon month
    of docs/performance.md) at 5, 20 and all 67 turbines of the layout: every unit holds at
    most the sites that fit the unit budget, whatever the farm (a bigger farm has more
    units, not bigger ones), and the units of a chunk cover every site once, in layout
    order."""
    import pandas as pd

    layout = pd.read_csv(LAYOUT, encoding="utf-8-sig")
    turbines = layout.loc[layout["type"] == "turbine", "name"].tolist()
    assert len(turbines) == 67
    for n in (5, 20, 67):
        path = tmp_path / f"farm{n}.toml"
        path.write_text(farm_text(vessels=[VESSEL.as_posix()], sites=turbines[:n],
                                  end="2022-10-31", hours=range(6, 13), at_sea_h=9.0))
        sc = Scenario.from_toml(path)
        per_site = sizing.site_bytes(sc, 30, n_vessels=1)
        assert per_site == 30 * 7 * 541 * sizing.STEP_BYTES  # trips × steps of 60 s × bytes
        fit = sizing.UNIT_BYTES // per_site
        jobs = units.unit_jobs(sc, 30)
        groups = {}
        for j in jobs:
            groups.setdefault(str(j.first_day)[:10], []).append(j.sites)
        assert list(groups) == ["2022-10-01", "2022-10-31"]  # 30 days, then 1
        for chunk in groups.values():
            covered = np.concatenate([np.arange(lo, hi) for lo, hi in chunk])
            np.testing.assert_array_equal(covered, np.arange(n))
            assert max(hi - lo for lo, hi in chunk) <= fit
            assert len(chunk) == -(-n // fit)  # as few units as fit
        assert [j.index for j in jobs] == list(range(len(jobs)))
    assert fit < 20  # the larger farms were split


def test_peak_memory_flat_as_the_farm_grows(tmp_path, monkeypatch):
    """Units of two sites: the peak memory (Python allocations: numpy's) of a run of twelve
    sites is about that of four, well under what holding the twelve sites' results would
    add."""
    import tracemalloc

    import pandas as pd

    layout = pd.read_csv(LAYOUT, encoding="utf-8-sig")
    turbines = layout.loc[layout["type"] == "turbine", "name"].tolist()
    peaks, held = {}, 0
    for n in (2, 4, 12):  # the first: imports and the per-process RAO tables, not measured
        path = tmp_path / f"farm{n}.toml"
        path.write_text(farm_text(vessels=[VESSEL.as_posix()], sites=turbines[:n],
                                  end="2022-10-02"))
        sc = Scenario.from_toml(path)
        monkeypatch.setattr(sizing, "UNIT_BYTES", 2 * sizing.site_bytes(sc, 2, n_vessels=1))
        tracemalloc.start()
        out = runs.run_chunked(sc, out=tmp_path / f"{n}.nc", chunk_days=2, window_grid=False)
        peaks[n] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        with xr.open_dataset(out) as ds:
            held = ds.nbytes  # what keeping every site's trips in memory would cost
    assert len(units.unit_jobs(sc, 2)) == 6
    growth = peaks[12] - peaks[4]
    assert held > 2e6
    # eight more sites (two thirds of ``held``, more with the copies stacking them) add
    # less than a quarter of ``held`` to the peak
    assert growth < 0.25 * held, (peaks, held)


def test_a_trips_only_run_is_one_unit_a_chunk_with_the_same_results(farm, tmp_path,
                                                                    monkeypatch):
    """Without per-step results the per-step budget does not apply: a budget of one site
    still gives one unit of all five sites a chunk (two units for two days), and the file
    holds the reference's per-trip variables and window grid."""
    sc, reference = farm
    monkeypatch.setattr(sizing, "UNIT_BYTES", budget_for(sc, 1, 1))
    assert len(units.unit_jobs(sc, 1)) == 10  # with steps: five groups a day
    jobs = units.unit_jobs(sc, 1, keep_steps=False)
    assert [j.sites for j in jobs] == [(0, 5), (0, 5)]
    seen = []
    out = runs.run_chunked(sc, out=tmp_path / "trips.nc", chunk_days=1, keep_steps=False,
                           progress=lambda done, total: seen.append((done, total)))
    assert seen == [(0, 2), (1, 2), (2, 2)]
    ref_trips, ref_grid = load_results(reference)
    got, grid = load_results(out)
    xr.testing.assert_identical(ref_trips.drop_dims("step"), got)
    xr.testing.assert_identical(ref_grid, grid)


def test_the_progress_bar_names_what_it_counts(farm):
    from owm_panel.cli import run_units_word

    sc, _ = farm
    assert run_units_word(sc, trips_only=False) == "units (days × sites)"
    assert run_units_word(sc, trips_only=True) == "chunks of days"
    single = Scenario.from_dict({**sc.to_dict(), "farm": {}}, base_dir=sc.base_dir)
    assert run_units_word(single, trips_only=False) == "chunks of days"


def test_a_long_run_warns_of_depth_limited_states_as_a_single_run_does(tmp_path):
    """A point series over a 1 m constant depth: Hs is held to 0.78 × 1 m on most states. The
    chunked run (two chunks) gives the single run's warnings word for word, the
    depth-limited one with the same counts per phase and the same first state; the count is
    that of the states at sea whose total Hs is exactly 0.78·h."""
    from owm_panel import vessel, windows
    from owm_panel.scenario import run

    sc = Scenario.from_dict({
        "name": "NORA3 over 1 m",
        "data": {"metocean": [METOCEAN.as_posix()], "depth": 1.0, "vessel": VESSEL.as_posix(),
                 "fill": {"water_level": 0.0, "current_speed": 0.0}},
        "route": {"out": [[1.20, 53.20, 21.0], [1.37877, 53.2648, 0.0]], "back_speed_kn": 21.0},
        "schedule": {"start": "2022-10-01", "end": "2022-10-04", "departure_hours": [7, 10],
                     "operation_hours": 3.0, "max_time_at_sea_hours": 6.0},
        "engine": {"name": "cached"}}, base_dir=tmp_path)
    single = run(sc)
    trips = single.trips
    expected = windows.data_notes(trips, rao=vessel.read_rao(VESSEL))
    line = next(n for n in expected if "limited by the depth" in n)
    at_sea = (trips["phase"] >= 0).values
    hs = np.hypot(trips["hs_sea"].values, trips["hs_swell"].values)
    capped = at_sea & np.isclose(hs, 0.78 * 1.0, rtol=0, atol=1e-9)
    assert 0 < capped.sum() < at_sea.sum()
    assert line.startswith(f"{int(capped.sum())} of {int(at_sea.sum())} states at sea had Hs "
                           "limited by the depth")
    notes = []
    runs.run_chunked(sc, out=tmp_path / "chunked.nc", chunk_days=2, notes=notes.append)
    assert notes == expected
    notes = []
    runs.run_chunked(sc, out=tmp_path / "trips.nc", chunk_days=2, keep_steps=False,
                     notes=notes.append)
    assert notes == expected
