"""The data card's new plan and a constant-depth scenario in the app's session model (no
browser): a plan from the shipped NORA3 sample, a port and a site, as ``owm-panel new`` makes
it, opened and run in the session; uploads kept in the session's own folder; what a run
assumed said in words; a ``[data] depth`` scenario opened, run and switched to a bathymetry
file and back.

The data folder is a temporary copy holding the NORA3 sample only; expected values are
counted from the sample's CSV (pandas) and from trips' own steps, and the downloaded TOML is
run through the CLI's path (``Scenario.from_toml`` + ``scenario.run``).
"""

import asyncio
import concurrent.futures
import shutil
import tomllib

import numpy as np
import pandas as pd
import pytest
from app_fixtures import phase_max

from owm_panel.app.state import SAMPLE_DIR, PlanState
from owm_panel.app.state.data import MAX_DATA_UPLOAD_BYTES
from owm_panel.app.state.new_plan import NewPlanState
from owm_panel.scenario import Scenario
from owm_panel.scenario import run as run_scenario

PORT, SITE = "0.850,52.973", "1.380,53.270"  # the Dudgeon port and turbine


@pytest.fixture(scope="module")
def nora3(shared_data):
    return next((shared_data / "metocean").glob("NORA3_*.csv"))


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory, nora3):
    root = tmp_path_factory.mktemp("new_plan_data")
    shutil.copy(nora3, root / nora3.name)
    return root


def _sync(coro):
    """Run a coroutine to completion on a fresh loop in another thread (a browser test of the
    same process may run a loop in this one)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def _listing(folder):
    return sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*"))


@pytest.fixture(scope="module")
def made(data_dir, nora3):
    """A session of the default plan (Horns Rev 3, a bathymetry file) given a new plan from the
    NORA3 sample, the port and the site, with a 20 m constant depth."""
    before = _listing(data_dir)
    plan = PlanState(data_dir=data_dir)
    new = NewPlanState(plan)
    new.param.update(metocean_files=[str((data_dir / nora3.name).resolve())], port=PORT,
                     site=SITE, depth=20.0, bathymetry_file=None)
    ran = _sync(new.make_and_run())
    return {"plan": plan, "new": new, "ran": ran, "before": before}


def test_a_new_plan_from_the_nora3_sample_becomes_the_session_and_runs(made, data_dir, nora3):
    plan, new = made["plan"], made["new"]
    assert made["ran"], (new.error, plan.error)
    assert new.error == plan.error == ""
    sc = plan.scenario
    # the session's scenario is the new plan: its route from the port to the site, the file
    assert sc.route_out[0][:2] == pytest.approx([0.850, 52.973])
    assert sc.route_out[-1][:2] == pytest.approx([1.380, 53.270])
    assert [plan.folder.resolve(sc.path(p)) for p in sc.metocean] == [
        (data_dir / nora3.name).resolve()]
    assert sc.depth == 20.0 and sc.bathymetry == ""
    assert plan.scenario_file.startswith("new: ")
    # one trip per departure hour (7) on every day the CSV covers (pandas' count)
    days = pd.to_datetime(pd.read_csv(nora3, comment="#").iloc[:, 0]).dt.normalize().nunique()
    ev = plan.evaluated
    assert ev.sizes["trip"] == 7 * days == 644
    trips = plan.last_run.trips
    feasible = ((phase_max(trips, "msi", 0) <= 25.0) & (phase_max(trips, "bow_heave", 1) <= 0.6)
                & (phase_max(trips, "msi", 2) <= 50.0))
    assert np.array_equal(ev["feasible"].values, feasible)
    assert 0 < feasible.sum() < feasible.size  # a quarter of North Sea autumn: some of each
    # the findings in words: the file, the fills, the route, the period
    text = " ".join(new.findings)
    for words in ("File NORA3_", "Assumed water level 0 m", "Assumed current 0 m/s",
                  "Route: ", "Period: 2022-10-01 – 2022-12-31"):
        assert words in text
    # nothing written into the data folder
    assert _listing(data_dir) == made["before"]


def test_the_new_plans_toml_round_trips_and_runs_as_the_cli_runs_it(made, data_dir,
                                                                    tmp_path):
    plan, new = made["plan"], made["new"]
    assert new.filename().endswith(".toml")
    text = new.download().decode("utf-8")
    path = tmp_path / "plan.toml"
    shutil.copy(next(data_dir.glob("NORA3_*.csv")), tmp_path)
    path.write_text(text, encoding="utf-8")
    back = Scenario.from_toml(path)
    session = plan.scenario
    assert back.to_dict()["route"] == session.to_dict()["route"]
    assert back.to_dict()["schedule"] == session.to_dict()["schedule"]
    assert back.depth == session.depth and back.fill == session.fill
    # owm-panel run's path on the downloaded file gives the session's trips
    res = run_scenario(back)
    assert np.array_equal(res.trips["departure"].values, plan.evaluated["departure"].values)
    for name in ("msi", "bow_heave"):
        for phase in (0, 1, 2):
            assert np.allclose(phase_max(res.trips, name, phase),
                               phase_max(plan.last_run.trips, name, phase), equal_nan=True)


def test_what_the_run_assumed_is_said_in_words(made):
    plan = made["plan"]
    assert plan.evaluated.attrs["filled"]  # the run's own record
    words = plan.assumed()
    # the NORA3 file has no water level and no current: both assumed, and the constant depth
    for part in ("water level 0 m", "current 0 m/s", "a constant depth of 20 m"):
        assert part in words
    # the map says it too, and draws no bathymetry
    assert plan.depth_text() == "constant depth 20 m"
    assert plan.bathymetry() is None


def test_a_run_of_complete_data_assumed_nothing():
    plan = PlanState()  # the shipped forecast: water level, currents, wind and a bathymetry
    assert _sync(plan.run()), plan.error
    assert "filled" not in plan.evaluated.attrs
    assert plan.assumed() == "" and plan.depth_text() == ""


def test_map_clicks_set_the_port_then_the_site(data_dir):
    new = NewPlanState(PlanState(data_dir=data_dir))
    assert not new.tap(1.0, 53.0)  # "route": a click adds a waypoint, not the new plan's
    new.pick = "port"
    assert new.tap(0.85, 52.973) and new.port == "0.85000,52.97300"
    assert new.pick == "site"  # the site is asked for next
    assert new.tap(1.38, 53.27) and new.site == "1.38000,53.27000"
    assert new.pick == "route"
    # the rings on the map stand at the clicked points
    from owm_panel.app import plots
    from owm_panel.app.new_plan_view import picked_points

    rings = plots.new_plan_columns(picked_points(new.port, new.site))
    assert np.column_stack([rings["lon"], rings["lat"]]).tolist() == [[0.85, 52.973],
                                                                      [1.38, 53.27]]
    assert list(rings["info"]) == ["New plan's port", "New plan's site"]
    new.plan.running = True  # a run of the session is going on: said, nothing made
    assert not _sync(new.make_and_run())
    assert "a run is going on" in new.error and new.text == ""


def test_an_upload_is_kept_in_the_session_folder_never_over_a_file(data_dir, nora3):
    before = _listing(data_dir)
    plan = PlanState(data_dir=data_dir)
    new = NewPlanState(plan)
    data = nora3.read_bytes()
    assert len(data) <= MAX_DATA_UPLOAD_BYTES
    assert new.upload("NORA3 upload.csv", data), new.error
    assert new.upload("NORA3 upload.csv", data), new.error  # the same name again
    first, second = (plan.folder.resolve(p) for p in new.metocean_files)
    assert first != second and first.parent == second.parent == plan.folder.uploads
    assert first.read_bytes() == second.read_bytes() == data
    assert not first.parent.is_relative_to(data_dir)
    assert plan.folder.label(first).startswith("upload/")
    assert _listing(data_dir) == before  # the data folder untouched
    # the plan made from an upload runs; its download names the file by its name
    new.param.update(metocean_files=[str(first)], port=PORT, site=SITE)
    assert _sync(new.make_and_run()), new.error
    raw = tomllib.loads(new.text)
    assert raw["data"]["metocean"] == [first.name]
    # every chooser names its files by label, never by a server folder
    for chooser in (new.param.metocean_files, new.param.vessel_file, plan.param.metocean_files,
                    plan.param.vessel_file):
        labels = [k for k, v in chooser.names.items() if v is not None]
        assert labels and all(k.startswith(("data/", "samples/", "upload/")) for k in labels)
    assert "keep the file beside" in new.findings[-1]


@pytest.mark.parametrize("name, size, match", [
    ("waves.txt", 10, "expected a metocean file ending in .nc or .csv"),
    ("big.csv", MAX_DATA_UPLOAD_BYTES + 1, f"expected 1 to {MAX_DATA_UPLOAD_BYTES} bytes"),
    ("empty.nc", 0, "0 bytes"),
])
def test_a_bad_upload_is_one_line_and_writes_nothing(data_dir, name, size, match):
    plan = PlanState(data_dir=data_dir)
    new = NewPlanState(plan)
    assert not new.upload(name, b"x" * size)
    assert match in new.error and "\n" not in new.error
    assert new.metocean_files == [] and plan.folder.uploads is None


@pytest.mark.parametrize("changes, match", [
    ({"metocean_files": []}, "no metocean file"),
    ({"site": "1.38"}, "site = '1.38'; expected LON,LAT"),
    # a site inland of the Wash: every way to it crosses land
    ({"site": "-1.0,52.8"}, "land"),
    ({"depth": None}, "no bathymetry file and no constant depth"),
])
def test_a_refused_new_plan_is_one_line_and_keeps_the_session(data_dir, nora3, changes,
                                                             match):
    plan = PlanState(data_dir=data_dir)
    title = plan.scenario.title
    new = NewPlanState(plan)
    new.param.update(metocean_files=[str((data_dir / nora3.name).resolve())], port=PORT,
                     site=SITE, depth=20.0)
    new.param.update(**changes)
    assert not _sync(new.make_and_run())
    assert match in new.error and "\n" not in new.error
    assert new.text == "" and new.findings == []
    assert plan.scenario.title == title and plan.error == ""


def test_a_constant_depth_scenario_opens_runs_and_takes_a_bathymetry_file(made, data_dir,
                                                                          tmp_path):
    # the new plan's TOML, uploaded as a scenario file into a session of the forecast
    plan = PlanState(data_dir=data_dir)
    assert plan.bathymetry_file is not None and plan.bathymetry() is not None
    assert plan.load_upload("depth_plan.toml", made["new"].download()), plan.error
    assert plan.scenario.depth == 20.0 and plan.bathymetry_file is None
    assert plan.bathymetry() is None and "constant depth 20 m" in plan.depth_text()
    assert _sync(plan.run()), plan.error
    assert plan.evaluated.sizes["trip"] == 644
    # a bathymetry file chosen replaces the constant depth; none brings a depth back
    bathymetry = str((SAMPLE_DIR / "horns_rev3_bathymetry.nc").resolve())
    plan.bathymetry_file = bathymetry
    assert plan.scenario.depth is None and plan.scenario.bathymetry == bathymetry
    assert plan.depth_text() == ""
    plan.bathymetry_file = None
    assert plan.scenario.bathymetry == "" and plan.scenario.depth == 20.0
    # a depth typed in replaces the file
    plan.bathymetry_file = bathymetry
    plan.scenario.depth = 15.0
    assert plan.scenario.bathymetry == "" and plan.bathymetry_file is None
    assert plan.snapshot().depth == 15.0  # a valid scenario: one of the two
