"""owm_panel: motion-based weather windows for crew transfer vessels at offshore wind farms.

Data flows one way: inputs (:mod:`metocean`, :mod:`vessel`, :mod:`route`) → states
(:mod:`trips`) → responses (:mod:`spectra`, :mod:`response`, :mod:`comfort`, :mod:`engine`) →
windows (:mod:`windows`) → comparisons (:mod:`compare`) → views (:mod:`owm_panel.app`).
Importing the package imports nothing heavy; import the modules you need.
"""

__version__ = "0.1.0"
