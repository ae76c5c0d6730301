"""The app's plots: pure builders, data in, plain Bokeh figures out (no state, no Panel, no
I/O), one module per view — :mod:`~owm_panel.app.plots.map`,
:mod:`~owm_panel.app.plots.grid`, :mod:`~owm_panel.app.plots.trip`,
:mod:`~owm_panel.app.plots.charts` — on the conventions of
:mod:`~owm_panel.app.plots.figure`.

Colours follow the seed's figures [1]_: phases cyan (sail-out), yellow (operation), pink
(sail-in) as in its Figures 8–9; window cells green (within the limit) or red (above it),
night shaded grey, as in its Figure 10; grey true positives under the coloured disagreements
(false positives and false negatives) as in its Figure 11.

References
----------
.. [1] F. Tomaselli, M. Dixen, R. Bolaños Sanchez and O. Tornfeldt Sørensen, "Decision-making
   tool for offshore wind operation and maintenance based on vessel motions," Frontiers in
   Marine Science, vol. 7, 588624, 2021. :doi:`10.3389/fmars.2020.588624`
"""

from .charts import *  # noqa: F403
from .grid import *  # noqa: F403
from .map import *  # noqa: F403
from .trip import *  # noqa: F403
