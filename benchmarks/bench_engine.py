"""Benchmark (issue 2): bow heave and MSI of 100,000 sea + swell states on a 200-point grid.

Prints, in one run, the vectorised direct engine against a plain per-state Python loop doing the
same physics (the way per-state tools are written: interpolate the RAO dataset at the state with
xarray, build the two spectra, integrate), as a ratio, plus the cached engine. The loop is timed
on a subset and scaled per state (it would take minutes on all of them).

    python benchmarks/bench_engine.py [--states 100000] [--loop-states 300]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from owm_panel import comfort, engine, response, spectra, vessel
from owm_panel.constants import KNOT

ROOT = Path(__file__).resolve().parents[1]


def load_rao():
    path = ROOT / "sample_data" / "demo_ctv.nc"
    if path.exists():
        return vessel.read_rao(path), path.name
    sys.path.insert(0, str(ROOT / "tests"))
    from rao_fixtures import analytic_rao

    return analytic_rao(), "analytic test RAO (demo_ctv.nc not built)"


def random_states(n, rng, rao):
    depth = rng.uniform(float(rao.depth.min()), float(rao.depth.max()), n)
    return engine.SeaStates.from_partitions(
        hs=np.c_[rng.uniform(0.1, 2.5, n), rng.uniform(0.0, 1.2, n)],
        tp=np.c_[rng.uniform(2.5, 8.0, n), rng.uniform(5.0, 18.0, n)],
        beta=rng.uniform(0.0, 360.0, (n, 2)),
        speed=rng.uniform(0.0, 21.0 * KNOT, n),
        depth=depth,
    )


def per_state_loop(rao, states, omega, bow_x, bow_y):
    """The plain reference: one state at a time with xarray, the same physics as the engine
    (|H|² of heave and of the bow point formed on the RAO nodes, interpolated linearly)."""
    full = vessel.mirror_headings(rao) if float(rao.heading.max()) <= 180 else rao
    wrap = full.isel(heading=[0]).assign_coords(heading=[360.0])  # close the circle
    full = xr.concat([full, wrap], dim="heading")
    h = full["rao"]
    bow = h.sel(dof="heave") - bow_x * h.sel(dof="pitch") + bow_y * h.sel(dof="roll")
    power = xr.concat([np.abs(h.sel(dof="heave")) ** 2, np.abs(bow) ** 2], dim="channel")
    # onto the engine's ω grid as the engine does (amplitude linear in ω, zero above the table)
    power = np.sqrt(power).interp(omega=omega, kwargs={"fill_value": 0.0}) ** 2
    msi = np.empty(len(states))
    bow_sig = np.empty(len(states))
    for i in range(len(states)):
        m = np.zeros(3)
        mb = 0.0
        for p in range(2):
            if states.hs[i, p] <= 0:
                continue
            pw = power.interp(depth=states.depth[i], speed=states.speed[i],
                              heading=states.beta[i, p] % 360.0).values
            s = spectra.jonswap(omega, states.hs[i, p], states.tp[i, p])
            we = spectra.encounter_frequency(omega, states.speed[i], states.beta[i, p],
                                             states.depth[i])  # fmt: skip
            m += response.response_moments(omega, s, np.sqrt(pw[0]), we)
            mb += response.response_moments(omega, s, np.sqrt(pw[1]), we, orders=(0,))[0]
        msi[i] = comfort.msi_from_moments(m[1], m[2])
        bow_sig[i] = response.significant_amplitude(mb)
    return msi, bow_sig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=100_000)
    ap.add_argument("--loop-states", type=int, default=300)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(2)
    rao, label = load_rao()
    states = random_states(args.states, rng, rao)
    tables = engine.prepare_tables(rao, channels=("heave", "bow"))
    bow_x, bow_y = (float(v) for v in rao.attrs["bow_point"][:2])

    direct = engine.DirectEngine(tables)
    direct.moments(states.take(slice(0, 100)))  # warm-up
    t0 = time.perf_counter()
    m, _ = direct.moments(states)
    s = engine.motion_summary(tables, m)
    t_direct = time.perf_counter() - t0

    sub = states.take(slice(0, args.loop_states))
    t0 = time.perf_counter()
    msi_loop, bow_loop = per_state_loop(rao, sub, tables.omega, bow_x, bow_y)
    t_loop = (time.perf_counter() - t0) / len(sub)

    t0 = time.perf_counter()
    cached = engine.CachedEngine(tables, cache=False)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    mc, _ = cached.moments(states)
    sc = engine.motion_summary(tables, mc)
    t_cached = time.perf_counter() - t0

    # same physics: the two must agree to the engine's table round-off
    agree = np.median(np.abs(bow_loop / s["bow"][: len(sub)] - 1))
    agree_msi = np.median(np.abs(msi_loop - s["msi"][: len(sub)]))
    big = s["msi"] > 1
    rel_cached = np.abs(sc["msi"] - s["msi"])[big] / s["msi"][big]
    print(f"RAO database: {label}; {args.states:,} states (sea + swell), "
          f"{tables.omega.size}-point ω grid")
    rate = args.states / t_direct
    print(f"direct engine, vectorised : {t_direct:8.2f} s  ({rate:,.0f} states/s)")
    print(f"per-state Python loop     : {t_loop * args.states:8.1f} s  (timed on {len(sub)} "
          f"states, {1 / t_loop:,.0f} states/s)")
    print(f"ratio loop / direct       : {t_loop * args.states / t_direct:8.1f} ×")
    print(f"cached engine             : {t_cached:8.2f} s  (+ {t_build:.1f} s to build its "
          f"tables once), {t_direct / t_cached:.0f}× faster than direct")
    p99 = np.percentile(rel_cached, 99)
    print(f"cached vs direct MSI (MSI > 1 %): p99 relative error {p99:.2%}")
    print(f"loop vs direct (same physics): bow heave median relative difference {agree:.1e}, "
          f"MSI median difference {agree_msi:.1e} %-points")


if __name__ == "__main__":
    main()
