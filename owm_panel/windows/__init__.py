"""Weather windows: per-trip criteria and the per-day × per-hour window grid.

The ``windows`` module turns the per-step motions of simulated trips (the ``trips/1`` dataset of
:mod:`owm_panel.trips`, see ``docs/conventions.md``, "Trip results") into go/no-go decisions
with the seed's criteria (Table 2 of [1]_):

========== ============== =====================
Phase      MSI [%]        Δ_bow^sig [m]
========== ============== =====================
sail-out   ≤ 25           –
operation  –              ≤ 0.60 (4 rungs × 0.20)
sail-in    ≤ 50           –
========== ============== =====================

and the seed's Figure 10 product: per day and hour the bow heave at the site, the maximum MSI
of a Port→Site transit and of a Site→Port transit departing that hour, against the same limits,
with the hours of daylight at the site.

Decisions are split in two so that limits can change live (the app's sliders): a trip's
physics is reduced once to its phase maxima and *running-maximum records* by
:func:`phase_maxima`; :func:`apply_criteria` then judges any limits from that summary alone.
The first step at which a limit ``L`` is exceeded is always a record (a step whose value is
above every earlier one of its phase), so the records answer "where and when did it first
fail" for any ``L`` without the step data.

Missing-data policy (docs/missing_data.md): a step whose state could not be computed
(``state_unknown`` or a NaN motion) makes its phase's maximum NaN and the phase not feasible; if
the phase is required the trip is ``unknown`` and never feasible. A phase without any step
counts as unknown too. A known exceedance is still reported as the trip's ``failure`` when the
trip is also unknown. Padding steps (phase −1, not at sea) are ignored.

References
----------
.. [1] F. Tomaselli, M. Dixen, R. Bolaños Sanchez and O. Tornfeldt Sørensen, "Decision-making
   tool for offshore wind operation and maintenance based on vessel motions," Frontiers in
   Marine Science, vol. 7, 588624, 2021. :doi:`10.3389/fmars.2020.588624`
.. [2] NOAA Global Monitoring Laboratory, "General solar position calculations" (sunrise and
   sunset at a solar zenith of 90.833°), used through the ``astral`` package.
"""

from __future__ import annotations

from .criteria import (
    FAILURE_NAMES,
    PHASES,
    Criteria,
    apply_criteria,
    evaluate_trips,
    phase_maxima,
)
from .explain import (
    daily_table,
    data_notes,
    depth_limited_line,
    explain,
    phase_words,
    unknown_words,
)
from .grid import (
    GRID_SYMBOLS,
    departure_columns,
    departure_hours_of,
    departure_span,
    farm_grid,
    format_farm_grid,
    format_grid,
    window_grid,
)

__all__ = [
    "FAILURE_NAMES",
    "GRID_SYMBOLS",
    "PHASES",
    "Criteria",
    "apply_criteria",
    "daily_table",
    "data_notes",
    "departure_columns",
    "departure_hours_of",
    "departure_span",
    "depth_limited_line",
    "evaluate_trips",
    "explain",
    "farm_grid",
    "format_farm_grid",
    "format_grid",
    "phase_maxima",
    "phase_words",
    "unknown_words",
    "window_grid",
]

