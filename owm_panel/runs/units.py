"""The units of work of a long run: chunks of whole days × groups of a farm's sites.

A unit is simulated, held in memory and written to its part file alone, so the memory a run
needs is that of one unit: its days (``chunk_days``) times its sites, which are as many as fit
:data:`owm_panel.sizing.UNIT_BYTES` of per-step results (at least one,
:func:`owm_panel.sizing.unit_sites`). The number of sites of a farm then adds units, not
memory. The assembly (:class:`owm_panel.runs.assembly.Assembly`) writes each unit
into its (site, trip) slice of the results file.

Units are numbered time-major: the site groups of the first chunk, then those of the second…
A scenario without a farm has one group (no ``site`` dim): its units are its chunks.
"""

from __future__ import annotations

import pandas as pd

from ..scenario import Scenario
from ..sizing import unit_sites
from .chunk import Job
from .layout import farm_sites

__all__ = ["unit_jobs"]


def unit_jobs(scenario: Scenario, chunk_days: int, *, keep_steps: bool = True) -> list[Job]:
    """The units of a run, in order: every chunk of ``chunk_days`` days, each split into
    groups of :func:`owm_panel.sizing.unit_sites` sites (``Job.sites``; ``None`` without a
    farm). Without the per-step results (``keep_steps=False``, ``--trips-only``) a chunk is
    one unit of every site: each site's steps are dropped as soon as it is simulated, so the
    per-step budget does not apply."""
    days = pd.date_range(scenario.start, scenario.end, freq="1D").values
    per_day = len(scenario.departure_hours)
    n_sites = len(farm_sites(scenario) or [])
    n_vessels = len(getattr(scenario, "vessels", None) or [None])
    size = (0 if not n_sites else n_sites if not keep_steps else
            unit_sites(scenario, chunk_days, n_sites=n_sites, n_vessels=n_vessels))
    groups = [(lo, min(lo + size, n_sites)) for lo in range(0, n_sites, size)] if size else [None]
    jobs = []
    for k in range(0, days.size, chunk_days):
        sel = days[k:k + chunk_days]
        for sites in groups:
            jobs.append(Job(len(jobs), sel[0], sel[-1], k * per_day, sites))
    return jobs
