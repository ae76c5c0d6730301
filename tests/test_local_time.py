"""Local time beside UTC (issue 23): the site's time zone, chosen in the scenario or inferred
from the port's position, shown beside the UTC times; summer time ends on the right day."""

from __future__ import annotations

import calendar
import datetime as dt
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from owm_panel import cli
from owm_panel.app.state.words import day_lines, local_time_label, site_zone
from owm_panel.errors import ScenarioError
from owm_panel.local_time import local_clock, time_zone, zone_at, zone_note
from owm_panel.scenario import Scenario

SAMPLES = Path(__file__).resolve().parents[1] / "sample_data"
FORECAST = SAMPLES / "horns_rev3_forecast.toml"
ZONE = "Europe/Copenhagen"


def last_sunday_of_october(year: int) -> dt.date:
    """The day EU summer time ends (Directive 2000/84/EC: the last Sunday of October)."""
    last = calendar.monthrange(year, 10)[1]
    day = dt.date(year, 10, last)
    return day - dt.timedelta(days=(day.weekday() - 6) % 7)


def expected_local(utc: str) -> pd.Timestamp:
    return pd.Timestamp(utc, tz="UTC").tz_convert(ZONE)


def test_summer_time_ends_on_the_last_sunday_of_october_in_copenhagen():
    """The day before the change 07:00 UTC is 09:00 CEST (UTC+2), the day after 08:00 CET
    (UTC+1): the EU rule and pandas' own conversion, each computed here."""
    change = last_sunday_of_october(2018)
    assert change == dt.date(2018, 10, 28)
    before, after = (f"{change + dt.timedelta(days=d)} 07:00" for d in (-1, 1))
    assert expected_local(before).utcoffset() == dt.timedelta(hours=2)
    assert expected_local(after).utcoffset() == dt.timedelta(hours=1)
    assert local_clock(before, ZONE) == f"{expected_local(before):%H:%M} CEST" == "09:00 CEST"
    assert local_clock(after, ZONE) == f"{expected_local(after):%H:%M} CET" == "08:00 CET"
    assert local_time_label(np.datetime64(f"{change} 07:00"), ZONE) == " (08:00 CET)"
    assert local_time_label(before, "UTC") == "" and local_time_label(before, None) == ""


def test_the_window_grid_hover_gives_each_departures_local_time_across_the_change():
    """The grid's cells name their departure in UTC and in the site's time, an hour apart on
    either side of the end of summer time (the offsets computed here with pandas)."""
    from owm_panel.app import plots

    BLOCKS = ("bow_heave_site", "msi_max_out", "msi_max_in")
    change = last_sunday_of_october(2018)
    dates = np.array([change - dt.timedelta(days=1), change + dt.timedelta(days=1)],
                     dtype="datetime64[ns]")
    hours = np.array([6.0, 7.0])
    values = np.full((2, 2), 0.3)
    grid = xr.Dataset(
        {name: (("date", "hour"), values) for name in BLOCKS}
        | {f"ok_{name}": (("date", "hour"), np.ones((2, 2), bool)) for name in BLOCKS}
        | {"daylight": (("date", "hour"), np.ones((2, 2), bool))},
        coords={"date": dates, "hour": hours},
        attrs={"bow_heave_limit": 0.6, "msi_sail_out_limit": 25.0, "msi_sail_in_limit": 25.0})
    figure = plots.window_grid_plot(grid, zone=ZONE)
    data = next(r.data_source.data for r in figure.renderers if "hour" in r.data_source.data)
    shown = set(zip(data["date"], data["hour"], strict=True))
    for day in dates:
        for h in hours:
            utc = pd.Timestamp(day) + pd.Timedelta(hours=h)
            local = expected_local(str(utc))
            label = (f"{int(h):02d}:00 UTC ({local:%H:%M} "
                     f"{'CEST' if local.utcoffset() == dt.timedelta(hours=2) else 'CET'})")
            assert (f"{pd.Timestamp(day):%a %d %b}", label) in shown, (label, shown)
    assert "08:00 CEST" in str(shown) and "07:00 CET" in str(shown)


def judged(departures, feasible):
    dep = np.array(departures, dtype="datetime64[ns]")
    return xr.Dataset({"departure": ("trip", dep), "feasible": ("trip", np.array(feasible)),
                       "unknown": ("trip", np.zeros(dep.size, bool))})


def test_the_day_lines_give_the_local_times_beside_utc_across_the_change():
    """One line a day; with the site's zone the runs of go departures are marked UTC and
    followed by the local times, which shift by an hour across the last Sunday of October."""
    days = ["2018-10-27", "2018-10-29"]
    deps = [f"{d}T{h:02d}:00" for d in days for h in (6, 7, 8)]
    ev = judged(deps, [True, True, False, False, True, True])
    plain, local = day_lines(ev), day_lines(ev, zone=ZONE)
    assert plain == ["Sat 27 Oct: go 06:00–07:00, 2 of 3 departures",
                     "Mon 29 Oct: go 07:00–08:00, 2 of 3 departures"]
    a, b = (expected_local(f"{days[0]} {h}:00") for h in ("06", "07"))
    c, d = (expected_local(f"{days[1]} {h}:00") for h in ("07", "08"))
    assert local == [f"Sat 27 Oct: go 06:00–07:00 UTC ({a:%H:%M}–{b:%H:%M} CEST), 2 of 3 "
                     "departures",
                     f"Mon 29 Oct: go 07:00–08:00 UTC ({c:%H:%M}–{d:%H:%M} CET), 2 of 3 "
                     "departures"]
    assert "08:00–09:00 CEST" in local[0] and "08:00–09:00 CET" in local[1]
    assert day_lines(ev.assign(feasible=ev["feasible"] & False), zone=ZONE)[0] == (
        "Sat 27 Oct: no-go, 0 of 3 departures")


def test_the_zone_is_inferred_from_the_port_or_chosen_in_the_scenario(tmp_path):
    """Esbjerg (the forecast sample's port) is in Denmark's zone and Aberdeen in Britain's;
    ``schedule.time_zone`` overrides the port's and is written back to the file."""
    assert zone_at(8.4, 55.48) == "Europe/Copenhagen"
    assert zone_at(-2.08, 57.14) == "Europe/London"
    sc = Scenario.from_toml(FORECAST)
    assert sc.time_zone is None and "time_zone" not in sc.to_dict()["schedule"]
    assert time_zone(sc) == ("Europe/Copenhagen", "inferred from the port's position")
    raw = tomllib.loads(FORECAST.read_text(encoding="utf-8"))
    raw["schedule"]["time_zone"] = "Europe/London"
    chosen = Scenario.from_dict(raw, base_dir=SAMPLES)
    assert time_zone(chosen) == ("Europe/London", "chosen") and site_zone(chosen) == (
        "Europe/London")
    path = chosen.save(tmp_path / "plan.toml")
    assert Scenario.from_toml(path).time_zone == "Europe/London"
    # display only: the departures and the physics are those of the same plan in UTC
    np.testing.assert_array_equal(chosen.departures(), sc.departures())
    assert chosen.physics_key()[0] == sc.physics_key()[0]


def test_an_unknown_zone_is_one_line_naming_the_key():
    raw = tomllib.loads(FORECAST.read_text(encoding="utf-8"))
    raw["schedule"]["time_zone"] = "Mars/Olympus"
    with pytest.raises(ScenarioError) as exc:
        Scenario.from_dict(raw, base_dir=SAMPLES, source="plan.toml")
    assert str(exc.value) == ("scenario 'plan.toml': 'schedule.time_zone' = 'Mars/Olympus'; "
                              "expected an IANA time-zone name, e.g. 'Europe/Copenhagen' or "
                              "'UTC'")


def test_the_run_command_says_times_are_utc_and_names_the_local_zone(capsys):
    sc = Scenario.from_toml(FORECAST)
    offset = expected_local(f"{sc.start} 12:00").utcoffset() // dt.timedelta(hours=1)
    assert zone_note(sc) == ("Times are UTC; local time at the site: Europe/Copenhagen "
                             f"(inferred from the port's position), CET = UTC+{offset} on the "
                             "first and the last day")
    assert cli.main(["run", str(FORECAST), "--quiet"]) == 0
    assert zone_note(sc) in capsys.readouterr().out.splitlines()


def test_the_windows_command_names_the_local_zone_of_the_results(tmp_path, capsys):
    sc = Scenario.from_toml(FORECAST)
    out = tmp_path / "res.nc"
    assert cli.main(["run", str(FORECAST), "--quiet", "--out", str(out)]) == 0
    capsys.readouterr()
    assert cli.main(["windows", str(out)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == zone_note(sc)
