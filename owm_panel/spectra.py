"""Wave spectra, dispersion and encounter frequency.

The ``spectra`` module holds the sea-state physics that every response computation starts from:
the JONSWAP spectrum of one partition (sea or swell) with exact normalisation, conversions
between peak and mean periods, the finite-depth wavenumber, the encounter frequency of a moving
vessel, and optional cos-2s directional spreading.

All functions broadcast with the usual numpy rules, so many sea states are evaluated against one
frequency grid at once: ``jonswap(omega, hs[:, None], tp[:, None])`` has shape
``(n_states, n_omega)``. No function loops over states.

References
----------
.. [1] K. Hasselmann et al., "Measurements of wind-wave growth and swell decay during the Joint
   North Sea Wave Project (JONSWAP)," Dtsch. Hydrogr. Z., Reihe A, no. 12, 1973.
.. [2] Z. Guo, "Simple and explicit solution of wave dispersion equation," Coastal Engineering,
   vol. 45, pp. 71–74, 2002.
.. [3] J. Longuet-Higgins, D. Cartwright and N. Smith, "Observations of the directional spectrum
   of sea waves using the motions of a floating buoy," in Ocean Wave Spectra, Prentice-Hall, 1963.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy import integrate, special

from .constants import GRAVITY
from .errors import InputError

__all__ = [
    "cos2s_weights",
    "encounter_frequency",
    "hs_total",
    "jonswap",
    "jonswap_constant",
    "period_ratios",
    "relative_heading",
    "tm01_from_tp",
    "tm02_from_tp",
    "tp_from_tm01",
    "tp_from_tm02",
    "wavenumber",
]


def _shape(x, gamma, sigma_a, sigma_b):
    """Un-normalised JONSWAP shape in x = ω/ωp: x⁻⁵·exp(−1.25 x⁻⁴)·γ^r."""
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        half_inv_var = np.where(x <= 1.0, 0.5 / sigma_a**2, 0.5 / sigma_b**2)
        r = np.exp(-((x - 1.0) ** 2) * half_inv_var)
        inv = 1.0 / x
        inv4 = (inv * inv) ** 2
        # x⁻⁵·exp(−1.25x⁻⁴)·γ^r in one exp: γ^r = exp(r·ln γ)
        g = inv4 * inv * np.exp(r * np.log(gamma) - 1.25 * inv4)
    return np.where(x > 0, g, 0.0)


def _shape_moment(order, gamma, sigma_a, sigma_b):
    """∫₀^∞ xⁿ·shape(x) dx, split at the peak where σ jumps."""
    f = lambda x: x**order * float(_shape(np.float64(x), gamma, sigma_a, sigma_b))  # noqa: E731
    lo, _ = integrate.quad(f, 0.0, 1.0, limit=200, epsabs=0, epsrel=1e-12)
    hi, _ = integrate.quad(f, 1.0, np.inf, limit=200, epsabs=0, epsrel=1e-12)
    return lo + hi


def _check_gamma(gamma, sigma_a, sigma_b):
    if not np.isfinite(gamma) or gamma < 1.0:
        raise InputError(f"JONSWAP gamma = {gamma!r}; expected a finite value ≥ 1 [-]")
    if not (sigma_a > 0 and sigma_b > 0):
        raise InputError(
            f"JONSWAP sigma_a, sigma_b = {sigma_a!r}, {sigma_b!r}; expected positive values [-]"
        )


@lru_cache(maxsize=64)
def _constant(gamma: float, sigma_a: float, sigma_b: float) -> float:
    _check_gamma(gamma, sigma_a, sigma_b)
    return 1.0 / (16.0 * (5.0 / 16.0) * _shape_moment(0, gamma, sigma_a, sigma_b))


def jonswap_constant(gamma=3.3, *, sigma_a=0.07, sigma_b=0.09):
    r"""Exact normalisation constant C(γ) of the JONSWAP spectrum.

    Parameters
    ----------
    gamma : float, default 3.3
        Peak enhancement factor. [-]
    sigma_a, sigma_b : float, default 0.07, 0.09
        Spectral width below / above the peak. [-]

    Returns
    -------
    float
        C(γ) such that :math:`\int_0^\infty S\,d\omega = H_s^2/16` exactly. [-]

    Notes
    -----
    .. math:: C(\gamma) = \left[16 \int_0^\infty \tfrac{5}{16} x^{-5}
              e^{-1.25 x^{-4}} \gamma^{r(x)} dx\right]^{-1}

    computed numerically once per (γ, σa, σb) and cached. C(3.3) = 0.6557598. The DNV fit
    1 − 0.287 ln γ is 0.24 % high in m0 at γ = 3.3 and is not used.
    """
    return _constant(float(gamma), float(sigma_a), float(sigma_b))


def _first(values, bad):
    """'first -1.0 at index (2, 0)' for an error message."""
    if values.ndim == 0:
        return f"first {float(values)!r}"
    idx = tuple(int(i) for i in np.unravel_index(np.argmax(bad), values.shape))
    return f"first {float(values[idx])!r} at index {idx}"


def _validate_state(hs, tp):
    hs = np.asarray(hs, dtype=float)
    tp = np.asarray(tp, dtype=float)
    bad_hs = ~np.isfinite(hs) | (hs < 0)
    if bad_hs.any():
        raise InputError(
            f"hs has {int(bad_hs.sum())} negative or NaN value(s) ({_first(hs, bad_hs)}); "
            "expected finite values ≥ 0 [m]"
        )
    hs_b, tp_b = np.broadcast_arrays(hs, tp)
    bad_tp = (hs_b > 0) & ~(np.isfinite(tp_b) & (tp_b > 0))
    if bad_tp.any():
        raise InputError(
            f"tp has {int(bad_tp.sum())} value(s) ≤ 0 or NaN where hs > 0 "
            f"({_first(tp_b, bad_tp)}); expected finite values > 0 [s]"
        )
    return hs, tp


def jonswap(omega, hs, tp, gamma=3.3, *, sigma_a=0.07, sigma_b=0.09):
    r"""JONSWAP variance density of one partition (sea or swell) on an angular frequency grid.

    Parameters
    ----------
    omega : array-like
        Absolute (earth-fixed) angular frequency, > 0. [rad s⁻¹]
    hs : array-like
        Significant wave height of the partition, ≥ 0. A partition with ``hs == 0`` contributes
        nothing, whatever its period. [m]
    tp : array-like
        Peak period, > 0 where ``hs > 0``. [s]
    gamma : float, default 3.3
        Peak enhancement factor, ≥ 1 (one value per call). [-]
    sigma_a, sigma_b : float, default 0.07, 0.09
        Spectral width below / above the peak. [-]

    Returns
    -------
    numpy.ndarray
        One-sided S(ω), the broadcast of the inputs. [m² s rad⁻¹]

    Raises
    ------
    owm_panel.errors.InputError
        Negative or NaN ``hs``; ``tp`` ≤ 0 or NaN where ``hs > 0``; ``gamma < 1``.

    Notes
    -----
    .. math:: S(\omega) = C(\gamma)\,\tfrac{5}{16}\,H_s^2\,\omega_p^4\,\omega^{-5}
              \exp\!\left[-1.25\,(\omega_p/\omega)^4\right]\gamma^{r},\qquad
              r = \exp\!\left[-\frac{(\omega-\omega_p)^2}{2\sigma^2\omega_p^2}\right]

    with ωp = 2π/Tp, σ = σa for ω ≤ ωp and σb above, and the exact C(γ) of
    :func:`jonswap_constant` (Hasselmann et al. 1973 [1]_; physics reference §2). S(f) in m²/Hz
    is 2π·S(ω).

    Examples
    --------
    >>> om = np.linspace(0.05, 8.0, 4000)
    >>> m0 = np.trapezoid(jonswap(om, 1.0, 6.0), om)
    >>> round(4 * np.sqrt(m0), 3)
    1.0
    """
    hs, tp = _validate_state(hs, tp)
    c = jonswap_constant(gamma, sigma_a=sigma_a, sigma_b=sigma_b)
    omega = np.asarray(omega, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        wp = 2.0 * np.pi / tp
        x = omega / wp
        s = c * (5.0 / 16.0) * hs**2 / wp * _shape(x, float(gamma), sigma_a, sigma_b)
    # hs == 0 with tp NaN gives NaN·0; a calm partition is exactly zero.
    return np.where(hs > 0, s, 0.0)


@lru_cache(maxsize=64)
def _ratios(gamma: float, sigma_a: float, sigma_b: float) -> tuple[float, float]:
    _check_gamma(gamma, sigma_a, sigma_b)
    m0 = _shape_moment(0, gamma, sigma_a, sigma_b)
    m1 = _shape_moment(1, gamma, sigma_a, sigma_b)
    m2 = _shape_moment(2, gamma, sigma_a, sigma_b)
    return m0 / m1, float(np.sqrt(m0 / m2))


def period_ratios(gamma=3.3, *, sigma_a=0.07, sigma_b=0.09):
    r"""Mean-to-peak period ratios Tm01/Tp and Tm02/Tp of the JONSWAP shape.

    Parameters
    ----------
    gamma : float, default 3.3
        Peak enhancement factor. [-]
    sigma_a, sigma_b : float
        Spectral widths. [-]

    Returns
    -------
    tuple of float
        (Tm01/Tp, Tm02/Tp): 0.83433 and 0.77740 at γ = 3.3, 0.77177 and 0.71037 at γ = 1. [-]

    Notes
    -----
    Tm01 = m0/m1 and Tm02 = √(m0/m2) of the spectrum in Hz; the ratios follow from the
    moments of the shape in x = f/fp and are exact for the γ in use (physics reference §2).
    """
    return _ratios(float(gamma), float(sigma_a), float(sigma_b))


def tp_from_tm01(tm01, *, gamma=3.3):
    """Peak period from the mean period Tm01 of a JONSWAP sea. [s] (see :func:`period_ratios`)"""
    return np.asarray(tm01, dtype=float) / period_ratios(gamma)[0]


def tp_from_tm02(tm02, *, gamma=3.3):
    """Peak period from the zero-crossing period Tm02 of a JONSWAP sea. [s]"""
    return np.asarray(tm02, dtype=float) / period_ratios(gamma)[1]


def tm01_from_tp(tp, *, gamma=3.3):
    """Mean period Tm01 of a JONSWAP sea of peak period ``tp``. [s]"""
    return np.asarray(tp, dtype=float) * period_ratios(gamma)[0]


def tm02_from_tp(tp, *, gamma=3.3):
    """Zero-crossing period Tm02 of a JONSWAP sea of peak period ``tp``. [s]"""
    return np.asarray(tp, dtype=float) * period_ratios(gamma)[1]


def hs_total(hs_sea, hs_swell):
    """Total significant wave height of independent partitions, √(Hs_sea² + Hs_swell²). [m]"""
    return np.hypot(np.asarray(hs_sea, dtype=float), np.asarray(hs_swell, dtype=float))


def wavenumber(omega, depth=None):
    r"""Wavenumber of linear waves from the dispersion relation.

    Parameters
    ----------
    omega : array-like
        Angular frequency, ≥ 0. [rad s⁻¹]
    depth : array-like or None
        Water depth, > 0; ``None`` or ``inf`` for deep water. Broadcasts with ``omega``. [m]

    Returns
    -------
    numpy.ndarray
        k solving :math:`\omega^2 = g k \tanh(k h)`. [rad m⁻¹]

    Notes
    -----
    Deep water: :math:`k = \omega^2/g`. Finite depth: Guo's explicit approximation [2]_
    (error < 0.75 %) refined by three Newton steps, which brings the relative error below 1e-12
    with a fixed, vectorised cost.
    """
    omega = np.asarray(omega, dtype=float)
    k_deep = omega**2 / GRAVITY
    if depth is None:
        return k_deep
    h = np.asarray(depth, dtype=float)
    if np.any(h <= 0) or np.any(np.isnan(h)):
        raise InputError(f"depth must be > 0 [m]; got min {np.nanmin(h)!r} or NaN")
    omega, h = np.broadcast_arrays(omega, h)
    k_deep = omega**2 / GRAVITY
    finite = np.isfinite(h) & (k_deep * np.where(np.isfinite(h), h, 1.0) < 20.0)
    hf = np.where(finite, h, 1.0)
    x = omega * np.sqrt(hf / GRAVITY)
    with np.errstate(divide="ignore", invalid="ignore"):
        kh = x**2 * (1.0 - np.exp(-(x**2.4908))) ** (-1.0 / 2.4908)
        kh = np.where(x > 0, kh, 0.0)
        y = x**2  # ω²h/g
        for _ in range(3):
            t = np.tanh(kh)
            f = kh * t - y
            df = t + kh * (1.0 - t**2)
            kh = np.where(df > 0, kh - f / df, kh)
    return np.where(finite, kh / hf, k_deep)


def encounter_frequency(omega, speed, heading_deg, depth=None):
    r"""Encounter frequency of waves met by a vessel moving through the water.

    Parameters
    ----------
    omega : array-like
        Absolute (earth-fixed) wave angular frequency. [rad s⁻¹]
    speed : array-like
        Vessel speed through the water. [m s⁻¹]
    heading_deg : array-like
        Relative wave heading β, the direction the waves travel in the body frame:
        180° head seas, 0° following. [°]
    depth : array-like or None
        Water depth for the dispersion relation; ``None`` for deep water. [m]

    Returns
    -------
    numpy.ndarray
        Signed ω_e; negative in following seas when the vessel overtakes the waves. [rad s⁻¹]

    Notes
    -----
    .. math:: \omega_e = \omega - k(\omega)\,U\cos\beta

    In following and quartering seas ω_e(ω) is not monotonic: it peaks at
    ω_e,max = g/(4U cos β) where ω = g/(2U cos β) (deep water), so responses must be integrated
    over the absolute frequency (physics reference §3).

    Examples
    --------
    >>> float(encounter_frequency(1.0, 10.0, 180.0))  # doctest: +ELLIPSIS
    2.01936...
    """
    k = wavenumber(omega, depth)
    return np.asarray(omega, dtype=float) - k * np.asarray(speed, dtype=float) * np.cos(
        np.deg2rad(heading_deg)
    )


def relative_heading(course_deg, wave_from_deg):
    r"""Relative wave heading β from the vessel course and a coming-from wave direction.

    Parameters
    ----------
    course_deg : array-like
        Vessel course (heading of the bow), clockwise from North. [°]
    wave_from_deg : array-like
        Nautical direction the waves come from, clockwise from North. [°]

    Returns
    -------
    numpy.ndarray
        :math:`\beta = (\psi - \theta_{from} - 180°) \bmod 360°` in [0, 360). 180° is head
        seas (waves from ahead), 90° waves coming from starboard (physics reference §1). [°]
    """
    return np.mod(np.asarray(course_deg, dtype=float) - np.asarray(wave_from_deg) - 180.0, 360.0)


def cos2s_weights(spread_s, n_directions):
    r"""Discrete cos-2s directional spreading: offsets from the mean direction and weights.

    Parameters
    ----------
    spread_s : float
        Spreading exponent s of :math:`D(\theta) \propto \cos^{2s}((\theta-\bar\theta)/2)`, > 0
        (s ≈ 1–5 for wind sea, 10–25 for swell). [-]
    n_directions : int
        Number of directions, odd so that the mean direction is one of them, ≥ 1.

    Returns
    -------
    offsets : numpy.ndarray
        Direction offsets from the mean, evenly spaced over (−180°, 180°). [°]
    weights : numpy.ndarray
        Share of the partition's energy in each direction; sums to 1. [-]

    Notes
    -----
    :math:`D(\theta) = G(s)\cos^{2s}(\Delta/2)` with
    :math:`G(s) = \Gamma(s+1)/(2\sqrt{\pi}\,\Gamma(s+\tfrac12))` normalised over 2π [3]_. The
    weights are D integrated over each direction bin (midpoint rule, renormalised so the
    discrete weights sum to exactly 1). ``n_directions == 1`` is long-crested (the seed).
    """
    n = int(n_directions)
    if n < 1 or n % 2 == 0:
        raise InputError(f"n_directions = {n_directions!r}; expected an odd integer ≥ 1")
    if not spread_s > 0:
        raise InputError(f"spreading exponent s = {spread_s!r}; expected a value > 0 [-]")
    if n == 1:
        return np.zeros(1), np.ones(1)
    width = 360.0 / n
    offsets = (np.arange(n) - n // 2) * width
    log_g = special.gammaln(spread_s + 1.0) - special.gammaln(spread_s + 0.5)
    d = np.exp(log_g) / (2.0 * np.sqrt(np.pi)) * np.cos(np.deg2rad(offsets) / 2.0) ** (
        2.0 * spread_s
    )
    w = d * np.deg2rad(width)
    return offsets, w / w.sum()
