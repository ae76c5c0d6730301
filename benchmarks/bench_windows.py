"""Benchmark: re-judging 1,300 trips for new limits from their phase maxima vs from the steps.

Run from the project root::

    .venv/bin/python benchmarks/bench_windows.py

Synthetic trips shaped like the seed's hindcast (1,267 trips, 60 s steps, 8.5 h at sea): sail-out
70 steps, operation 360, sail-in 70, padding to 510; MSI and bow heave are smooth random walks so
the running-maximum records are as many as in real series. Prints the median wall time of
``evaluate_trips`` (recompute from the step data), of ``phase_maxima`` (done once) and of
``apply_criteria`` (what a slider move costs), and their ratio.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import xarray as xr

from owm_panel.windows import Criteria, apply_criteria, evaluate_trips, phase_maxima

N_TRIP, N_STEP = 1300, 510
PHASES = ((0, 70), (1, 360), (2, 70))


def synthetic_trips(rng: np.random.Generator, *, n_trip: int = N_TRIP,
                    n_step: int = N_STEP) -> xr.Dataset:
    """A trips/1-shaped dataset with smooth motions and a few unknown states."""
    departure = (np.datetime64("2018-10-01T06:00", "ns")
                 + np.arange(n_trip) * np.timedelta64(3, "h"))
    time_ = departure[:, None] + np.arange(n_step)[None, :] * np.timedelta64(60, "s")
    phase = np.full((n_trip, n_step), -1, np.int8)
    start = 0
    for code, length in PHASES:
        phase[:, start:start + length] = code
        start += length
    walk = np.cumsum(rng.normal(0, 0.03, (n_trip, n_step)), axis=1)
    level = rng.uniform(0.2, 1.5, (n_trip, 1))
    bow_heave = np.abs(level * 0.5 + 0.1 * walk)
    msi = np.clip(level * 20 + 2 * walk, 0, 100)
    unknown = rng.random((n_trip, n_step)) < 2e-5
    dims = ("trip", "step")
    return xr.Dataset(
        {
            "departure": (("trip",), departure),
            "time": (dims, time_),
            "phase": (dims, phase),
            "lon": (dims, np.broadcast_to(np.linspace(8.4, 7.744, n_step), (n_trip, n_step))),
            "lat": (dims, np.broadcast_to(np.linspace(55.48, 55.65, n_step), (n_trip, n_step))),
            "msi": (dims, msi),
            "bow_heave": (dims, bow_heave),
            "hs": (dims, bow_heave * 2),
            "state_unknown": (dims, unknown),
        },
        attrs={"owm_panel_schema": "trips/1"},
    )


def median_time(function, repeat: int) -> float:
    """Median wall time of ``function()`` over ``repeat`` calls [s]."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    trips = synthetic_trips(np.random.default_rng(20181121))
    criteria = Criteria(msi_sail_out_limit=30.0, rungs=5)
    evaluate_trips(trips, criteria)  # warm-up
    full = median_time(lambda: evaluate_trips(trips, criteria), 15)
    reduce = median_time(lambda: phase_maxima(trips), 15)
    maxima = phase_maxima(trips)
    judge = median_time(lambda: apply_criteria(maxima, criteria), 200)
    print(f"trips × steps: {N_TRIP} × {N_STEP}, running-max records: {maxima.sizes['record']}")
    print(f"evaluate_trips (from the steps):     {full * 1e3:8.2f} ms")
    print(f"phase_maxima (once per run):         {reduce * 1e3:8.2f} ms")
    print(f"apply_criteria (per limit change):   {judge * 1e3:8.3f} ms")
    print(f"ratio evaluate_trips / apply_criteria: {full / judge:6.1f}×")


if __name__ == "__main__":
    main()
