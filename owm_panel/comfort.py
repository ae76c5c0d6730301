"""Passenger comfort: Motion Sickness Incidence and the Motion Sickness Dose Value.

The ``comfort`` module judges vertical motion by its effect on people: the Motion Sickness
Incidence of O'Hanlon & McCauley (1974), the seed's transit criterion, and the exposure-aware
Motion Sickness Dose Value of ISO 2631-1:1997 Annex D with its frequency weighting W_f.

Departures from the seed (physics reference §5):

- The seed's eq. 6 prints ``100·[0.5 + erf(z)]``. Read with the mathematical erf that gives
  negative incidences; the fit uses the *normal probability* function, so MSI = 100·Φ(z)
  = 50·[1 + erf(z/√2)], which is what :func:`msi` computes.
- The seed's eq. 10 takes the acceleration as 0.798·2·√m4, twice the mean absolute acceleration
  of a Gaussian process (0.798·√m4). ``measure="mean_abs"`` (default) uses the latter; the
  seed's value is offered as ``measure="seed"`` to reproduce the paper's thresholds.

References
----------
.. [1] J. F. O'Hanlon and M. E. McCauley, "Motion sickness incidence as a function of the
   frequency and acceleration of vertical sinusoidal motion," Aerospace Medicine, vol. 45,
   pp. 366–369, 1974.
.. [2] A. R. J. M. Lloyd, *Seakeeping: Ship Behaviour in Rough Weather*, Ellis Horwood, 1989.
.. [3] ISO 2631-1:1997, "Mechanical vibration and shock — Evaluation of human exposure to
   whole-body vibration — Part 1: General requirements," Annex D.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from .constants import GRAVITY
from .errors import InputError

__all__ = [
    "ACCELERATION_MEASURES",
    "MSI_FIT_RANGE_HZ",
    "acceleration_from_m4",
    "mean_encounter_frequency",
    "msdv",
    "msi",
    "msi_from_moments",
    "msi_in_fit_range",
    "vomiting_incidence",
    "wf_transfer",
    "wf_weighting",
]

#: Multipliers of √m4 giving the acceleration that enters the MSI (physics reference §5).
ACCELERATION_MEASURES = {
    "mean_abs": np.sqrt(2.0 / np.pi),  # 0.798: mean |a| of a Gaussian process (Lloyd 1989)
    "rms": 1.0,
    "seed": 2.0 * 0.798,  # the seed's eq. 10 as printed: twice the mean |a|
}
#: Frequency range [Hz] of the experiments behind the O'Hanlon & McCauley fit.
MSI_FIT_RANGE_HZ = (0.083, 0.7)


def msi(acceleration, frequency_hz):
    r"""Motion Sickness Incidence after 2 h of vertical motion (O'Hanlon & McCauley 1974).

    Parameters
    ----------
    acceleration : array-like
        Vertical acceleration amplitude measure, ≥ 0 (e.g. mean absolute acceleration). [m s⁻²]
    frequency_hz : array-like
        Frequency of the motion, ≥ 0. [Hz]

    Returns
    -------
    numpy.ndarray
        MSI in [0, 100]; 0 for zero acceleration or frequency; NaN where an input is NaN. [%]

    Notes
    -----
    .. math:: \mathrm{MSI} = 100\,\Phi(z),\quad z = \frac{\log_{10}(a/g) - \mu}{0.4},\quad
              \mu = 0.654 + 3.697\log_{10} f + 2.320(\log_{10} f)^2

    with Φ the standard normal CDF [1]_, [2]_. The seed's printed "0.5 + erf" is the
    normal-probability form (see the module notes). The fit was made for 0.083–0.7 Hz; outside
    it the value is computed anyway (see :func:`msi_in_fit_range`).

    Examples
    --------
    >>> round(float(msi(0.1 * 9.81, 0.2)), 4)
    30.5582
    """
    a = np.asarray(acceleration, dtype=float)
    f = np.asarray(frequency_hz, dtype=float)
    if np.any(a < 0) or np.any(f < 0):
        raise InputError(
            f"msi: acceleration (min {np.nanmin(a)!r} m/s²) and frequency (min {np.nanmin(f)!r}"
            " Hz) must be ≥ 0"
        )
    a, f = np.broadcast_arrays(a, f)
    with np.errstate(divide="ignore", invalid="ignore"):
        # the formula's operations in its order, in place (fewer temporaries, the same bits);
        # ``out`` keeps 0-d inputs arrays
        lf = np.log10(f, out=np.empty(f.shape))
        mu = np.multiply(lf, 3.697, out=np.empty(f.shape))
        mu += 0.654
        lf *= lf
        lf *= 2.320
        mu += lf
        z = np.divide(a, GRAVITY, out=lf)
        np.log10(z, out=z)
        z -= mu
        z /= 0.4
        out = special.ndtr(z, out=mu)
        out *= 100.0
    calm = (a == 0) | (f == 0)
    calm &= ~np.isnan(a + f)
    np.copyto(out, 0.0, where=calm)
    return out


def _measure_factor(measure):
    try:
        return ACCELERATION_MEASURES[measure]
    except (KeyError, TypeError):
        raise InputError(
            f"acceleration measure {measure!r} is unknown; expected one of "
            f"{', '.join(ACCELERATION_MEASURES)}"
        ) from None


def acceleration_from_m4(m4, *, measure="mean_abs"):
    """Vertical acceleration measure from the 4th encounter moment of heave. [m s⁻²]

    ``mean_abs``: 0.798·√m4; ``rms``: √m4; ``seed``: 0.798·2·√m4 (the seed's eq. 10, which
    reproduces the paper's thresholds).
    """
    m4 = np.asarray(m4, dtype=float)
    out = np.clip(m4, 0.0, None, out=np.empty(m4.shape))  # in place from here on
    np.sqrt(out, out=out)
    out *= _measure_factor(measure)
    return out


def mean_encounter_frequency(m2, m4):
    r"""Mean encounter frequency :math:`f = \sqrt{m_4/m_2}/2\pi` (seed eq. 11); 0 when calm. [Hz]"""
    m2, m4 = np.broadcast_arrays(np.asarray(m2, dtype=float), np.asarray(m4, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.clip(m4, 0.0, None, out=np.empty(m4.shape))  # in place from here on
        f /= m2
        np.sqrt(f, out=f)
        f /= 2.0 * np.pi
    np.copyto(f, 0.0, where=~(m2 > 0))
    np.copyto(f, np.nan, where=np.isnan(m2))
    return f


def msi_from_moments(m2, m4, measure="mean_abs"):
    r"""MSI from the 2nd and 4th encounter-frequency moments of the vertical motion.

    Parameters
    ----------
    m2 : array-like
        Second moment of heave (sea + swell summed), ∫ω_e²|H|²S dω. [m² s⁻²]
    m4 : array-like
        Fourth moment, ∫ω_e⁴|H|²S dω. [m² s⁻⁴]
    measure : {"mean_abs", "rms", "seed"}, default "mean_abs"
        Acceleration measure, see :func:`acceleration_from_m4`. ``"seed"`` reproduces the paper.

    Returns
    -------
    numpy.ndarray
        MSI in [0, 100]; 0 in calm water (m2 = 0), never NaN for finite input. [%]

    Notes
    -----
    a from :func:`acceleration_from_m4`, f from :func:`mean_encounter_frequency`, then
    :func:`msi` (seed eqs. 6, 10, 11; physics reference §5).
    """
    a = acceleration_from_m4(m4, measure=measure)
    f = mean_encounter_frequency(m2, m4)
    return msi(a, f)


def msi_in_fit_range(frequency_hz):
    """True where the frequency lies inside the fit's 0.083–0.7 Hz range (or the state is calm)."""
    f = np.asarray(frequency_hz, dtype=float)
    lo, hi = MSI_FIT_RANGE_HZ
    return ((f >= lo) & (f <= hi)) | (f == 0)


def wf_transfer(frequency_hz):
    r"""Complex ISO 2631-1 motion-sickness weighting W_f(j2πf). [-]

    Notes
    -----
    Band limiting :math:`H_h H_l` (f1 = 0.08 Hz, f2 = 0.63 Hz), transition :math:`H_t`
    (f4 = 0.25 Hz, Q4 = 0.86, f3 = ∞) and upward step :math:`H_s` (f5 = 0.0625 Hz, Q5 = 0.80,
    f6 = 0.1 Hz, Q6 = 0.80), ISO 2631-1:1997 Table 3 [3]_ (physics reference §6).
    """
    f = np.asarray(frequency_hz, dtype=float)
    p = 2j * np.pi * f
    w1, w2, w4, w5, w6 = (2.0 * np.pi * x for x in (0.08, 0.63, 0.25, 0.0625, 0.1))
    q4, q5, q6 = 0.86, 0.80, 0.80
    with np.errstate(divide="ignore", invalid="ignore"):
        hh = 1.0 / (1.0 + np.sqrt(2.0) * w1 / p + (w1 / p) ** 2)
    hh = np.where(f == 0, 0.0, hh)
    hl = 1.0 / (1.0 + np.sqrt(2.0) * p / w2 + (p / w2) ** 2)
    ht = 1.0 / (1.0 + p / (q4 * w4) + (p / w4) ** 2)
    hs = (w5 / w6) ** 2 * (1.0 + p / (q5 * w5) + (p / w5) ** 2) / (
        1.0 + p / (q6 * w6) + (p / w6) ** 2
    )
    return hh * hl * ht * hs


def wf_weighting(frequency_hz):
    """Magnitude |W_f| of the ISO 2631-1 motion-sickness weighting (see :func:`wf_transfer`). [-]

    Examples
    --------
    >>> round(float(wf_weighting(0.16)), 4)
    1.006
    """
    return np.abs(wf_transfer(frequency_hz))


def msdv(weighted_rms, duration_s):
    r"""Motion Sickness Dose Value of a steady exposure, :math:`a_{w,rms}\sqrt{T}`. [m s⁻¹·⁵]

    Parameters
    ----------
    weighted_rms : array-like
        W_f-weighted rms vertical acceleration. [m s⁻²]
    duration_s : array-like
        Exposure time. [s]

    Notes
    -----
    :math:`\mathrm{MSDV}_z = \sqrt{\int_0^T a_w^2(t)\,dt}` (ISO 2631-1 Annex D); along a trip
    the engine accumulates :math:`\sum a_{w,rms}^2\,\Delta t` step by step. Unlike the MSI it
    grows with exposure time.
    """
    return np.asarray(weighted_rms, dtype=float) * np.sqrt(np.asarray(duration_s, dtype=float))


def vomiting_incidence(msdv_value):
    """Expected vomiting incidence MSDV/3 (ISO 2631-1 Annex D, adults of both sexes). [%]"""
    return np.asarray(msdv_value, dtype=float) / 3.0
