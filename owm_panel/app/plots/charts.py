"""The comparison tab's charts and the validation scatter plots, as plain Bokeh figures.

Each chart is a class holding its ``figure`` and data sources, whose ``update`` replaces the
sources' columns (and the factors of a categorical axis), and a function of the same name in
lower case that returns the figure alone, for a page drawn once (the report, a notebook):

- :class:`ComparisonBars` (the seed's Figure 11): per pair of limits (MSI, bow heave) the
  shares of the trips both planners accept (grey) and on which they disagree (coloured),
  stacked;
- :class:`MonthlyBars` (the seed's Figure 12): the monthly success rates of both planners;
- :class:`ProbabilityPlot`: an ensemble's probability of success per departure;
- :class:`ValidationScatter`: predicted against measured values per window of a motion log.

Each draws an empty figure (or one zero bar) when its data are None.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from bokeh.models import (
    ColumnDataSource,
    DataRange1d,
    FactorRange,
    HoverTool,
    Legend,
    LegendItem,
    Range1d,
)
from bokeh.plotting import figure
from bokeh.transform import dodge

from .figure import columns, new_figure

__all__ = [
    "COMPARISON_COLOURS",
    "MONTHLY_COLOURS",
    "ComparisonBars",
    "MonthlyBars",
    "ProbabilityPlot",
    "ValidationScatter",
    "comparison_bars",
    "monthly_bars",
    "probability_plot",
    "validation_scatter",
]

#: Figure 11's bar colours: true positives grey under the disagreements, coloured.
COMPARISON_COLOURS = {"true positive": "#9e9e9e", "false positive": "#ef6c00",
                      "false negative": "#1e88e5"}
#: Figure 12's bar colours per planner.
MONTHLY_COLOURS = {"motions": "#6a3d9a", "Hs thresholds": "#9e9e9e"}

_NO_RESULTS = "no results"
_PAIR_LABEL = "MSI limit / bow-heave limit"
_FIGURE11 = "Motion planner vs calibrated Hs planner (Figure 11)"
_FIGURE12 = "Monthly success rate of both planners (Figure 12)"
#: Figure 12's columns per planner (the rates [%]).
_MONTHLY_COLUMNS = {"motions": "motions", "Hs thresholds": "hs_thresholds"}
_PROBABILITY_COLOUR = "#30a2da"


def _kind_column(kind: str) -> str:
    """The calibration's variable (and the source's column) of a kind of decision."""
    return kind.replace(" ", "_")


def _top_legend(fig: figure, items: list[LegendItem], ncols: int) -> None:
    """A legend above the plot area, ``ncols`` entries a row."""
    fig.add_layout(Legend(items=items, ncols=ncols, location="center", border_line_alpha=0,
                          background_fill_alpha=0, margin=2, padding=2), "above")


def _set_range(axis: Range1d, start, end) -> None:
    """Show ``start`` to ``end`` on a range, and return there on the toolbar's reset."""
    axis.update(start=start, end=end, reset_start=start, reset_end=end)


# --------------------------------------------------------------------------------------------
# Figure 11
# --------------------------------------------------------------------------------------------
class ComparisonBars:
    """The seed's Figure 11: per pair of limits (MSI, bow heave), the shares of the known
    trips that both planners accept (true positives, grey) and on which they disagree (false
    positives and false negatives, coloured), stacked.

    Parameters
    ----------
    calibration : xarray.Dataset or None
        :func:`owm_panel.compare.calibrate` (``true_positive``, ``false_positive``,
        ``false_negative`` [share of the known trips] on ``msi_limit`` [%] ×
        ``bow_heave_limit`` [m]). None: one zero bar, "no results".
    title : str, optional
        The figure's title; Figure 11's by default.
    width : int, optional
        Width [px]; as wide as its pane by default.
    """

    def __init__(self, calibration=None, *, title: str | None = None,
                 width: int | None = None):
        self.figure = new_figure(height=380, width=width, title=title or _FIGURE11,
                                 x_axis_label=_PAIR_LABEL, y_axis_label="Trips [%]",
                                 x_axis_type="auto", x_range=FactorRange(),
                                 y_range=DataRange1d(start=0))
        fig = self.figure
        fig.xaxis.major_label_orientation = math.pi / 2
        fig.xgrid.grid_line_color = None
        self.source = ColumnDataSource(data=self.columns(None))
        stack = [_kind_column(k) for k in COMPARISON_COLOURS]
        bars = fig.vbar_stack(stack, x="pair", width=0.8, source=self.source,
                              color=list(COMPARISON_COLOURS.values()), line_color="black",
                              name=list(COMPARISON_COLOURS))
        for kind, bar in zip(COMPARISON_COLOURS, bars, strict=True):
            fig.add_tools(HoverTool(renderers=[bar], tooltips=[
                (_PAIR_LABEL, "@pair"), ("kind", kind),
                ("Trips [%]", f"@{_kind_column(kind)}{{0.0}}")]))
        _top_legend(fig, [LegendItem(label=k, renderers=[b])
                          for k, b in zip(COMPARISON_COLOURS, bars, strict=True)], ncols=3)
        self.update(calibration)

    @staticmethod
    def columns(calibration) -> dict:
        """The bars' columns: ``pair`` ("25% / 0.6 m", MSI limit first) and per kind its
        share [%] (``true_positive``, ``false_positive``, ``false_negative``)."""
        kinds = [_kind_column(k) for k in COMPARISON_COLOURS]
        if calibration is None:
            return columns({"pair": [_NO_RESULTS], **{k: [0.0] for k in kinds}})
        msi = calibration["msi_limit"].values
        bow = calibration["bow_heave_limit"].values
        pairs = [f"{a:g}% / {b:.1f} m" for a in msi for b in bow]
        shares = {k: 100 * calibration[k].transpose("msi_limit", "bow_heave_limit")
                  .values.astype(float).ravel() for k in kinds}
        return columns({"pair": pairs, **shares})

    def update(self, calibration) -> None:
        """Draw ``calibration`` (see the class); None: one zero bar."""
        data = self.columns(calibration)
        self.figure.x_range.factors = [str(p) for p in data["pair"]]
        self.source.data = data


def comparison_bars(calibration, *, title: str | None = None,
                    width: int | None = None) -> figure:
    """The figure of a :class:`ComparisonBars` of ``calibration`` (see that class)."""
    return ComparisonBars(calibration, title=title, width=width).figure


# --------------------------------------------------------------------------------------------
# Figure 12
# --------------------------------------------------------------------------------------------
class MonthlyBars:
    """The seed's Figure 12: the monthly success rates of both planners, side by side.

    Parameters
    ----------
    monthly : xarray.Dataset or None
        :func:`owm_panel.compare.monthly_rates` (``success_rate_motion``,
        ``success_rate_hs`` [share of the month's known trips] on ``month``, "YYYY-MM").
        None: one pair of zero bars, "no results".
    title : str, optional
        The figure's title; Figure 12's by default.
    width : int, optional
        Width [px]; as wide as its pane by default.
    """

    def __init__(self, monthly=None, *, title: str | None = None, width: int | None = None):
        self.figure = new_figure(height=300, width=width, title=title or _FIGURE12,
                                 y_axis_label="Success rate [%]", x_axis_type="auto",
                                 x_range=FactorRange(),
                                 y_range=Range1d(0, 100))
        fig = self.figure
        fig.xgrid.grid_line_color = None
        self.source = ColumnDataSource(data=self.columns(None))
        items = []
        for offset, (planner, column) in zip((-0.2, 0.2), _MONTHLY_COLUMNS.items(), strict=True):
            bar = fig.vbar(x=dodge("month", offset, range=fig.x_range), top=column, width=0.4,
                           source=self.source, color=MONTHLY_COLOURS[planner],
                           line_color="black", name=planner)
            fig.add_tools(HoverTool(renderers=[bar], tooltips=[
                ("month", "@month"), ("planner", planner),
                ("Success rate [%]", f"@{column}{{0.0}}")]))
            items.append(LegendItem(label=planner, renderers=[bar]))
        _top_legend(fig, items, ncols=2)
        self.update(monthly)

    @staticmethod
    def columns(monthly) -> dict:
        """The bars' columns: ``month`` ("2018-11") and per planner its success rate [%]
        (``motions``, ``hs_thresholds``)."""
        if monthly is None:
            return columns({"month": [_NO_RESULTS], "motions": [0.0], "hs_thresholds": [0.0]})
        return columns({
            "month": [str(m) for m in monthly["month"].values],
            "motions": 100 * monthly["success_rate_motion"].values.astype(float),
            "hs_thresholds": 100 * monthly["success_rate_hs"].values.astype(float)})

    def update(self, monthly) -> None:
        """Draw ``monthly`` (see the class); None: zero bars."""
        data = self.columns(monthly)
        self.figure.x_range.factors = [str(m) for m in data["month"]]
        self.source.data = data


def monthly_bars(monthly, *, title: str | None = None, width: int | None = None) -> figure:
    """The figure of a :class:`MonthlyBars` of ``monthly`` (see that class)."""
    return MonthlyBars(monthly, title=title, width=width).figure


# --------------------------------------------------------------------------------------------
# Ensembles
# --------------------------------------------------------------------------------------------
class ProbabilityPlot:
    """An ensemble's probability of success per departure (the share of its members in which
    the trip is feasible), as a line through one point per departure.

    Parameters
    ----------
    probability : xarray.Dataset or None
        :func:`owm_panel.compare.probability_of_success` (``probability_of_success`` [share
        of the members] and ``departure`` on ``trip``; ``n_members`` in its attributes).
        None: an empty plot whose title says the data have no ensemble members.
    title : str, optional
        The figure's title; by default it gives the number of members, and is updated with
        the data.
    width : int, optional
        Width [px]; as wide as its pane by default.
    """

    def __init__(self, probability=None, *, title: str | None = None,
                 width: int | None = None):
        self.title = title
        self.figure = new_figure(height=260, width=width, x_axis_type="datetime",
                                 x_axis_label="Departure [UTC]", y_axis_label="P(success) [%]",
                                 x_range=Range1d(0, 1), y_range=Range1d(0, 100))
        self.source = ColumnDataSource(data=self.columns(None))
        fig = self.figure
        fig.line("departure", "probability", source=self.source, color=_PROBABILITY_COLOUR,
                 line_width=2)
        points = fig.scatter("departure", "probability", source=self.source, size=6,
                             color=_PROBABILITY_COLOUR)
        fig.add_tools(HoverTool(renderers=[points], tooltips=[
            ("Departure [UTC]", "@departure{%F %H:%M}"), ("P(success) [%]", "@probability{0}")],
            formatters={"@departure": "datetime"}))
        self.update(probability)

    @staticmethod
    def columns(probability) -> dict:
        """The plot's columns: ``departure`` (datetime64) and ``probability`` [%]."""
        if probability is None:
            return columns({"departure": np.array([], "datetime64[ns]"),
                            "probability": np.array([], float)})
        t = probability["departure"].values
        if t.ndim > 1:  # one row per member, all alike: the departures of the first
            t = t[0]
        return columns({"departure": t, "probability": 100 * probability[
            "probability_of_success"].values.astype(float)})

    @staticmethod
    def default_title(probability) -> str:
        """The title of the plot of ``probability``: its number of members, or that the data
        have none."""
        if probability is None:
            return "Probability of success (no ensemble members in the data)"
        return (f"Probability of success per departure "
                f"({int(probability.attrs['n_members'])} members)")

    def update(self, probability) -> None:
        """Draw ``probability`` (see the class); None: an empty plot."""
        data = self.columns(probability)
        self.figure.title.text = self.title or self.default_title(probability)
        if data["departure"].size:
            t = pd.DatetimeIndex(data["departure"])
            pad = max((t.max() - t.min()) / 40, pd.Timedelta(minutes=30))
            _set_range(self.figure.x_range, (t.min() - pad).to_datetime64(),
                       (t.max() + pad).to_datetime64())
        else:
            _set_range(self.figure.x_range, 0, 1)
        self.source.data = data


def probability_plot(probability, *, title: str | None = None,
                     width: int | None = None) -> figure:
    """The figure of a :class:`ProbabilityPlot` of ``probability`` (see that class)."""
    return ProbabilityPlot(probability, title=title, width=width).figure


# --------------------------------------------------------------------------------------------
# Validation (issue 10)
# --------------------------------------------------------------------------------------------
_VALIDATION = {"bow_heave": ("Significant bow heave", "m"), "msi": ("MSI (2 h)", "%"),
               "heave": ("Significant heave", "m")}


class ValidationScatter:
    """Predicted against measured values per window of a motion log, with the dashed 1:1
    line, on equal axes from 0 to a tenth above the largest value (windows whose prediction is
    unknown are left out).

    Parameters
    ----------
    quantity : {"bow_heave", "msi", "heave"}
        Significant bow heave [m], MSI (2 h) [%] or significant heave [m].
    stats : xarray.Dataset or None
        :func:`owm_panel.validation.window_statistics` of the log.
    predicted : xarray.Dataset or None
        :func:`owm_panel.validation.predict_windows` of the same windows. None (or ``stats``
        None): an empty plot.
    """

    def __init__(self, quantity: str = "bow_heave", *, stats=None, predicted=None):
        self.quantity = quantity
        name, unit = _VALIDATION[quantity]
        self.figure = new_figure(height=340, width=440, title=f"{name}: predicted vs measured",
                                 x_axis_label=f"Measured [{unit}]",
                                 y_axis_label=f"Predicted [{unit}]",
                                 x_range=Range1d(0, 1), y_range=Range1d(0, 1))
        fig = self.figure
        self.line = ColumnDataSource(data=columns({"x": [0.0, 1.0], "y": [0.0, 1.0]}))
        self.source = ColumnDataSource(data=self.columns(None, None, quantity))
        fig.line("x", "y", source=self.line, color="#9e9e9e", line_dash="dashed", line_width=2)
        points = fig.scatter("measured", "predicted", source=self.source, size=8,
                             color="#6a3d9a")
        fig.add_tools(HoverTool(renderers=[points], tooltips=[
            (f"Measured [{unit}]", "@measured{0.000}"),
            (f"Predicted [{unit}]", "@predicted{0.000}"), ("time", "@time")]))
        self.update(stats, predicted)

    @staticmethod
    def columns(stats, predicted, quantity: str) -> dict:
        """The points' columns: ``measured``, ``predicted`` (in the quantity's unit) and
        ``time`` (the window's start, "YYYY-MM-DD HH:MM" UTC)."""
        if stats is None or predicted is None:
            m, p, t = np.array([]), np.array([]), np.array([], "datetime64[ns]")
        else:
            ok = ~predicted["state_unknown"].values.astype(bool)
            m = stats[quantity].values[ok].astype(float)
            p = predicted[quantity].values[ok].astype(float)
            t = stats["time"].values[ok]
        return columns({"measured": m, "predicted": p,
                        "time": pd.DatetimeIndex(t).strftime("%Y-%m-%d %H:%M")})

    def update(self, stats, predicted) -> None:
        """Draw the windows of ``stats`` and ``predicted`` (see the class); either None: an
        empty plot."""
        data = self.columns(stats, predicted, self.quantity)
        top = float(np.nanmax(np.concatenate([data["measured"], data["predicted"],
                                              [0.0]]))) * 1.1 or 1.0
        _set_range(self.figure.x_range, 0.0, top)
        _set_range(self.figure.y_range, 0.0, top)
        self.line.data = columns({"x": [0.0, top], "y": [0.0, top]})
        self.source.data = data


def validation_scatter(stats, predicted, quantity: str = "bow_heave") -> figure:
    """The figure of a :class:`ValidationScatter` of ``quantity`` (see that class)."""
    return ValidationScatter(quantity, stats=stats, predicted=predicted).figure
