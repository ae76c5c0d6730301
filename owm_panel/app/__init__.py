"""The interactive planning app (``owm-panel serve``), in four layers.

- :mod:`owm_panel.app.state` — the session's plan as ``param`` models (no Panel, no HoloViews):
  files under the data folder, the scenario, live criteria, runs in a worker thread, selection.
- :mod:`owm_panel.app.plots` — the Bokeh figures, built from datasets and updated with new columns.
- :mod:`owm_panel.app.views` — thin ``pn.viewable.Viewer`` classes linking state and plots.
- :mod:`owm_panel.app.main` — ``create_app`` and ``serve``; the only module that calls
  ``pn.extension()``.

Importing this package imports nothing heavy.
"""
