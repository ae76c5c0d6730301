"""What every figure of the app shares: its tools, its sizing, and the way new data reach it.

Each plot of the app is a plain Bokeh figure, drawn once in a ``pn.pane.Bokeh``; a plot class
(:class:`~owm_panel.app.plots.trip.TripPlot`, …) holds the figure and its
``ColumnDataSource``\\ s, and its ``update`` method replaces their columns. New columns change
no model of the page's graph, so that a change costs what its data cost (issue 23); a plot of
another shape (more days, a constant depth) is a new figure.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from bokeh import events
from bokeh.plotting import figure

__all__ = ["TOOLS", "columns", "new_figure", "on_tap"]

#: The tools of a figure. The wheel zooms only once picked in the toolbar: over a plot it
#: scrolls the page.
TOOLS = ("pan", "box_zoom", "wheel_zoom", "reset", "save")


def new_figure(*, height: int, title: str = "", width: int | None = None,
               x_axis_label: str = "", y_axis_label: str = "", x_axis_type: str = "linear",
               x_range=None, y_range=None, tools: tuple[str, ...] = TOOLS,
               toolbar_location: str | None = "right",
               x_axis_location: str = "below") -> figure:
    """A figure of the app: as wide as its pane unless ``width`` [px] is given, ``height``
    [px] high, panning by drag, the wheel off until picked."""
    options = {"x_range": x_range, "y_range": y_range}
    fig = figure(title=title, height=height, x_axis_label=x_axis_label,
                 y_axis_label=y_axis_label, x_axis_type=x_axis_type, tools=list(tools),
                 toolbar_location=toolbar_location, x_axis_location=x_axis_location,
                 active_drag="pan" if "pan" in tools else "auto", active_scroll=None,
                 **({"width": width} if width else {"sizing_mode": "stretch_width"}),
                 **{k: v for k, v in options.items() if v is not None})
    fig.toolbar.logo = None
    fig.title.text_font_size = "12pt"
    fig.xgrid.grid_line_color = fig.ygrid.grid_line_color = "#e5e5e5"
    return fig


def columns(frame) -> dict:
    """The columns of a table (a ``pandas.DataFrame`` or a mapping of arrays) as the data of
    a ``ColumnDataSource``: one numpy array per column; an empty one of objects, sent as an
    empty list (BokehJS refuses an empty float array as a column of colours)."""
    if isinstance(frame, pd.DataFrame):
        frame = {c: frame[c].to_numpy() for c in frame.columns}
    return {c: np.asarray(v) if len(v) else np.array([], dtype=object)
            for c, v in frame.items()}


def on_tap(fig, callback) -> None:
    """Call ``callback(x, y)`` with the data coordinates of each click on ``fig``."""
    fig.on_event(events.Tap, lambda event: callback(event.x, event.y))
