"""Invariants and input errors of spectra, response and comfort (beyond the §8 table)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from owm_panel import comfort, response, spectra
from owm_panel.constants import GRAVITY
from owm_panel.errors import InputError

OMEGA = np.linspace(0.05, 8.0, 3000)


@settings(max_examples=60, deadline=None)
@given(
    hs=st.floats(0.01, 10.0),
    tp=st.floats(2.5, 20.0),
    gamma=st.sampled_from([1.0, 2.0, 3.3, 5.0, 7.0]),
    factor=st.floats(0.1, 5.0),
)
def test_m0_scales_with_hs_squared_and_recovers_hs(hs, tp, gamma, factor):
    om = np.linspace(0.02, 12.0, 6000)
    m0 = np.trapezoid(spectra.jonswap(om, hs, tp, gamma), om)
    m0b = np.trapezoid(spectra.jonswap(om, hs * factor, tp, gamma), om)
    assert m0b == pytest.approx(m0 * factor**2, rel=1e-12)
    assert 4 * np.sqrt(m0) == pytest.approx(hs, rel=2e-3)


def test_peak_at_tp():
    om = np.linspace(0.3, 3.0, 270_001)
    for tp in (3.5, 6.0, 12.0):
        s = spectra.jonswap(om, 1.0, tp)
        assert om[np.argmax(s)] == pytest.approx(2 * np.pi / tp, abs=1e-4)


def test_broadcast_many_states_against_one_grid():
    hs = np.array([0.5, 1.0, 2.0])
    tp = np.array([4.0, 6.0, 9.0])
    s = spectra.jonswap(OMEGA, hs[:, None], tp[:, None])
    assert s.shape == (3, OMEGA.size)
    np.testing.assert_allclose(s[1], spectra.jonswap(OMEGA, 1.0, 6.0))


def test_zero_hs_is_zero_even_without_period():
    s = spectra.jonswap(OMEGA[None, :], np.array([[0.0], [1.0]]), np.array([[np.nan], [6.0]]))
    assert np.all(s[0] == 0.0) and np.all(np.isfinite(s))
    assert s[1].max() > 0


@pytest.mark.parametrize(
    ("hs", "tp", "gamma", "match"),
    [
        (-1.0, 6.0, 3.3, r"hs has 1 negative or NaN value\(s\) \(first -1.0"),
        (np.nan, 6.0, 3.3, "hs has 1 negative or NaN"),
        (1.0, 0.0, 3.3, r"tp has 1 value\(s\) ≤ 0 or NaN where hs > 0 \(first 0.0"),
        (1.0, np.nan, 3.3, "tp has 1 value"),
        (1.0, 6.0, 0.5, r"JONSWAP gamma = 0.5; expected a finite value ≥ 1"),
    ],
)
def test_bad_sea_state_is_refused(hs, tp, gamma, match):
    with pytest.raises(InputError, match=match):
        spectra.jonswap(OMEGA, hs, tp, gamma)


def test_wavenumber_limits():
    om = np.array([0.2, 0.5, 1.0, 2.0])
    # deep water limit
    np.testing.assert_allclose(spectra.wavenumber(om, 5000.0), om**2 / GRAVITY, rtol=1e-12)
    # shallow water limit k → ω/√(gh)
    h = 0.05
    np.testing.assert_allclose(
        spectra.wavenumber(om[:1], h), om[:1] / np.sqrt(GRAVITY * h), rtol=1e-3
    )
    # relation satisfied across kh from shallow to deep, arrays of depths broadcasting
    depth = np.array([[1.0], [5.0], [35.0]])
    k = spectra.wavenumber(om, depth)
    np.testing.assert_allclose(GRAVITY * k * np.tanh(k * depth), om**2 + 0 * depth, rtol=1e-12)
    assert spectra.wavenumber(0.0, 10.0) == 0.0
    with pytest.raises(InputError, match="depth must be > 0"):
        spectra.wavenumber(om, -2.0)


def test_encounter_frequency_beam_seas_and_finite_depth():
    np.testing.assert_allclose(spectra.encounter_frequency(OMEGA, 8.0, 90.0), OMEGA, atol=1e-12)
    # shallower water: longer-than-deep-water k → larger Doppler shift in head seas
    deep = spectra.encounter_frequency(0.6, 5.0, 180.0)
    shallow = spectra.encounter_frequency(0.6, 5.0, 180.0, depth=5.0)
    assert shallow > deep


def test_relative_heading_convention():
    assert spectra.relative_heading(0.0, 0.0) == 180.0  # waves from ahead: head seas
    assert spectra.relative_heading(0.0, 90.0) == 90.0  # from starboard (east, course north)
    assert spectra.relative_heading(0.0, 180.0) == 0.0  # from astern: following
    assert spectra.relative_heading(90.0, 0.0) == 270.0  # from port


def test_cos2s_weights():
    off, w = spectra.cos2s_weights(2.0, 1)
    assert off.tolist() == [0.0] and w.tolist() == [1.0]
    off, w = spectra.cos2s_weights(4.0, 25)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(w, w[::-1])  # symmetric about the mean direction
    assert off[np.argmax(w)] == 0.0
    # the directional mean of cos(Δ) for cos-2s is s/(s+1)
    assert np.sum(w * np.cos(np.deg2rad(off))) == pytest.approx(4.0 / 5.0, rel=1e-3)
    with pytest.raises(InputError, match="odd integer"):
        spectra.cos2s_weights(2.0, 4)


@settings(max_examples=100, deadline=None)
@given(
    a1=st.floats(0.0, 20.0),
    a2=st.floats(0.0, 20.0),
    f=st.floats(0.01, 2.0),
)
def test_msi_monotonic_and_bounded(a1, a2, f):
    lo, hi = sorted((a1, a2))
    m_lo, m_hi = float(comfort.msi(lo, f)), float(comfort.msi(hi, f))
    assert 0.0 <= m_lo <= m_hi <= 100.0


def test_msi_calm_is_zero_not_nan():
    assert float(comfort.msi(0.0, 0.2)) == 0.0
    assert float(comfort.msi(1.0, 0.0)) == 0.0
    assert float(comfort.msi_from_moments(0.0, 0.0)) == 0.0
    assert np.isnan(comfort.msi(np.nan, 0.2))


def test_msi_errors():
    with pytest.raises(InputError, match="must be ≥ 0"):
        comfort.msi(-1.0, 0.2)
    with pytest.raises(InputError, match="acceleration measure 'peak' is unknown; expected one of"):
        comfort.msi_from_moments(1.0, 1.0, measure="peak")


def test_measures_order():
    m2, m4 = 0.3, 0.8
    seed = comfort.msi_from_moments(m2, m4, measure="seed")
    mean_abs = comfort.msi_from_moments(m2, m4, measure="mean_abs")
    rms = comfort.msi_from_moments(m2, m4, measure="rms")
    assert mean_abs < rms < seed


def test_msi_fit_range_flag():
    np.testing.assert_array_equal(
        comfort.msi_in_fit_range([0.05, 0.083, 0.3, 0.7, 0.9, 0.0]),
        [False, True, True, True, False, True],
    )


def test_response_moments_flat_rao_is_wave_moments():
    """|H| = 1 at zero speed: the response moments are the wave spectrum's own moments."""
    s = spectra.jonswap(OMEGA, 1.5, 7.0)
    m = response.response_moments(OMEGA, s, np.ones_like(OMEGA), OMEGA)
    np.testing.assert_allclose(m[0], np.trapezoid(s, OMEGA), rtol=1e-12)
    np.testing.assert_allclose(m[1], np.trapezoid(OMEGA**2 * s, OMEGA), rtol=1e-12)


def test_point_rao_symmetric_for_centreline_point():
    """Bow heave at y = 0 is the same for β and 360° − β: roll enters with y only."""
    rng = np.random.default_rng(1)
    h3, h4, h5 = rng.normal(size=(3, 50)) + 1j * rng.normal(size=(3, 50))
    a = response.point_transfer_function(h3, h4, h5, x=9.0, y=0.0)
    b = response.point_transfer_function(h3, -h4, h5, x=9.0, y=0.0)  # mirrored: roll flips
    np.testing.assert_array_equal(np.abs(a), np.abs(b))
    c = response.point_transfer_function(h3, h4, h5, x=9.0, y=1.0)
    d = response.point_transfer_function(h3, -h4, h5, x=9.0, y=1.0)
    assert not np.allclose(np.abs(c), np.abs(d))


def test_significant_amplitude_clips_roundoff():
    assert float(response.significant_amplitude(-1e-18)) == 0.0
    assert float(response.significant_amplitude(0.25)) == 1.0
