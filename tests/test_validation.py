"""Validation against measured motions: log readers, window statistics, synthetic logs."""

import numpy as np
import pytest
from test_trips import flat_bathymetry, point_series

from owm_panel import engine, validation, vessel
from owm_panel.errors import DataFileError


def _nmea(body):
    cs = 0
    for ch in body:
        cs ^= ord(ch)
    return f"${body}*{cs:02X}\n"


def test_csv_log(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text("# CTV motion log\ntime,lon,lat,heave_m,roll_deg,pitch_deg\n"
                 "2018-11-21T07:00:00.0,8.35,55.47,0.10,1.0,2.0\n"
                 "2018-11-21T07:00:00.5,8.35,55.47,-0.10,-1.0,-2.0\n")
    log = validation.read_motion_log(p, sensor_point=(2.0, 0.5))
    # heave at the reference point: z_s + x_s·θ − y_s·φ
    expect = 0.10 + 2.0 * np.deg2rad(2.0) - 0.5 * np.deg2rad(1.0)
    assert float(log["heave"][0]) == pytest.approx(expect)
    p.write_text("time,lon,lat,heave_m,roll_deg\n2018-11-21T07:00:00,8,55,0,0\n")
    with pytest.raises(DataFileError, match="has no column 'pitch_deg'"):
        validation.read_motion_log(p)
    p.write_text("time,lon,lat,heave_m,roll_deg,pitch_deg\nyesterday,8,55,0,0,0\n")
    with pytest.raises(DataFileError, match=r"row 2 .* cannot be read"):
        validation.read_motion_log(p)


def test_nmea_log_signs_positions_and_checksums(tmp_path):
    lines = [
        _nmea("GPZDA,070000.00,21,11,2018,00,00"),
        _nmea("GPGGA,070000.00,5528.2000,N,00821.0000,E,4,12,0.8,1.0,M,40.0,M,,"),
        _nmea("PASHR,070000.000,315.00,T,1.50,2.00,0.25,0.01,0.01,0.02,2,1"),
        _nmea("PASHR,070001.000,315.00,T,-1.50,-2.00,-0.25,0.01,0.01,0.02,2,1"),
        "$PASHR,070001.500,315.00,T,9.0,9.0,9.0,0.01,0.01,0.02,2,1*00\n",  # bad checksum
        _nmea("GPGGA,070002.00,5528.2600,N,00821.0600,E,4,12,0.8,1.0,M,40.0,M,,"),
        _nmea("PASHR,070002.000,315.00,T,0.00,0.00,0.00,0.01,0.01,0.02,2,1"),
    ]
    p = tmp_path / "mru.nmea"
    p.write_text("".join(lines))
    log = validation.read_motion_log(p)
    assert log.sizes["time"] == 3  # the corrupted sentence is skipped
    assert str(log["time"].values[0])[:19] == "2018-11-21T07:00:00"
    # PASHR pitch is bow up: internal pitch is bow down
    assert float(log["pitch"][0]) == -2.0 and float(log["roll"][0]) == 1.5
    assert float(log["heave"][0]) == 0.25 and float(log["heading"][0]) == 315.0
    # positions interpolated between the GGA fixes (55°28.2' N = 55.47° N)
    assert float(log["lat"][0]) == pytest.approx(55.47)
    assert float(log["lat"][1]) == pytest.approx(55.47 + 0.03 / 60)
    p.write_text("".join(lines[1:]))
    with pytest.raises(DataFileError, match="no \\$GPZDA sentence"):
        validation.read_motion_log(p)


def test_synthetic_log_reproduces_the_engine_within_sampling_error(rng):
    rao = vessel.read_rao("sample_data/demo_ctv.nc")
    depth, speed = 35.0, 0.0  # an RAO node, so complex and |H|² interpolation coincide
    parts = dict(hs=[1.0, 0.4], tp=[4.5, 9.0], beta=[180.0, 200.0])
    n_win = 8
    log = validation.synthetic_log(rao, speed=speed, depth=depth, duration_s=n_win * 1200.0,
                                   dt_s=0.5, rng=rng, course=0.0, **parts)
    bow = tuple(rao.attrs["bow_point"][:2])
    stats = validation.window_statistics(log, window="20min", bow_point=bow)
    assert stats.sizes["window"] == n_win
    # the same sea as a point series: waves from 0° (course 0 → β 180) and from 340° (β 200)
    met = point_series(hs_sea=1.0, tp_sea=4.5, dir_sea=0.0, hs_swell=0.4, tp_swell=9.0,
                       dir_swell=340.0, start="2018-11-21", end="2018-11-22")
    eng = engine.DirectEngine(engine.prepare_tables(rao))
    pred = validation.predict_windows(stats, met, flat_bathymetry(depth), eng)
    rel = stats["bow_heave"].values / pred["bow_heave"].values - 1
    # a 20-min estimate of 2·std has a few per cent sampling error (≈ 1/√(2·cycles·…)); its mean
    # over 8 windows must be unbiased within three standard errors
    assert abs(rel.mean()) < 3 * rel.std(ddof=1) / np.sqrt(n_win) + 0.01
    assert np.all(np.abs(rel) < 0.15)
    rel_msi = stats["msi"].values / pred["msi"].values - 1
    assert abs(rel_msi.mean()) < 3 * rel_msi.std(ddof=1) / np.sqrt(n_win) + 0.02
    cmp = validation.compare_windows(stats, pred, msi_limit=25.0, bow_heave_limit=0.6)
    assert cmp["bow_heave"]["n"] == n_win
    assert abs(cmp["bow_heave"]["bias"]) < 0.05 * float(pred["bow_heave"].mean())
    assert sum(cmp["decisions"].values()) == pytest.approx(1.0)
