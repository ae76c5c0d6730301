"""The pane of a plot: a Bokeh figure in a ``pn.pane.Bokeh``, in a box that carries the CSS
class tests and stylesheets find the plot by (a Bokeh pane does not pass its own
``css_classes`` on to the page)."""

from __future__ import annotations

import functools

import panel as pn

__all__ = ["FigurePane", "held"]


def held(watcher):
    """A view's watcher that changes figures' data, its changes sent as one message
    (``pn.io.hold``).

    The hold is also what makes such a change safe where Panel runs the callback that caused
    it without the document's lock (a table edit, an async button's callback): Bokeh refuses
    a direct change of a served document there, and Panel's hold sends the held changes itself,
    as it does for its own widgets.
    """
    @functools.wraps(watcher)
    def run(*args, **kwargs):
        with pn.io.hold():
            return watcher(*args, **kwargs)
    return run


class FigurePane(pn.viewable.Viewer):
    """A figure shown on the page; setting :attr:`object` shows another one in its place.

    Parameters
    ----------
    figure : bokeh.models.LayoutDOM
        A figure or a layout of figures (the trip's panels).
    css : str
        The box's CSS class (``owm-map``, ``owm-grid``, …).
    stretch : bool
        As wide as the page's column (a fixed-size figure, e.g. the map: False).
    """

    def __init__(self, figure, *, css: str, stretch: bool = True):
        super().__init__()
        mode = {"sizing_mode": "stretch_width"} if stretch else {}
        self._pane = pn.pane.Bokeh(figure, **mode)
        self._box = pn.Column(self._pane, css_classes=[css], margin=0, **mode)

    @property
    def object(self):
        """The figure shown."""
        return self._pane.object

    @object.setter
    def object(self, figure):
        self._pane.object = figure

    def __panel__(self):
        return self._box
