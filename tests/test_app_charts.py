"""The comparison tab's charts and the validation scatter plots (plain Bokeh figures) show
what their data say, recomputed here from hand-made trips, and update in place."""

import numpy as np
import pandas as pd
import param
import pytest
import xarray as xr
from bokeh.models import WheelZoomTool

from owm_panel import compare
from owm_panel.app import plots


def _maxima(n=60, seed=4):
    """Per-trip maxima of ``n`` trips, Hs on whole millimetres (as the calibration's grid)."""
    rng = np.random.default_rng(seed)
    dep = pd.date_range("2018-10-01 06:00", periods=n, freq="1D")
    data = {"msi_max_sail_out": rng.uniform(5, 50, n), "bow_heave_max_operation":
            rng.uniform(0.2, 1.2, n), "hs_max_sail_out": rng.integers(200, 2500, n) / 1000,
            "hs_max_operation": rng.integers(200, 2500, n) / 1000}
    data["msi_max_sail_in"] = data["msi_max_sail_out"]
    ds = xr.Dataset({k: ("trip", v) for k, v in data.items()},
                    coords={"trip": np.arange(n), "departure": ("trip", dep.values)})
    for p in ("sail_out", "operation", "sail_in"):
        ds[f"unknown_{p}"] = ("trip", np.zeros(n, bool))
    return ds


def _data(fig, column):
    """The data source of ``fig`` holding ``column``."""
    return next(r.data_source for r in fig.renderers if column in r.data_source.data)


def _members(n_members=5, n_trips=8, seed=1):
    """Evaluated trips of an ensemble: feasible or not at random, per member."""
    rng = np.random.default_rng(seed)
    shape = (n_members, n_trips)
    flags = {k: (("member", "trip"), rng.random(shape) < 0.6) for k in (
        "feasible", "feasible_sail_out", "feasible_operation", "feasible_sail_in")}
    flags["unknown"] = (("member", "trip"), np.zeros(shape, bool))
    dep = pd.date_range("2018-11-18 06:00", periods=n_trips, freq="1h").values
    return xr.Dataset(flags, coords={"departure": ("trip", dep)})


def test_figure11_stacks_per_pair_the_share_that_either_planner_accepts():
    """Per (MSI, bow heave) pair the grey and coloured shares add up to the trips that the
    motion planner or its calibrated Hs planner accepts, judged here trip by trip."""
    m = _maxima()
    msi, bow = [15.0, 25.0, 40.0], [0.4, 0.6, 0.9]
    cal = compare.calibrate(m, msi_limits=msi, bow_limits=bow)
    fig = plots.comparison_bars(cal)
    data = _data(fig, "true_positive").data
    assert list(fig.x_range.factors) == [f"{a:g}% / {b:.1f} m" for a in msi for b in bow]
    shown = data["true_positive"] + data["false_positive"] + data["false_negative"]
    k = 0
    for i, a in enumerate(msi):
        for j, b in enumerate(bow):
            motion = ((m["msi_max_sail_out"] <= a) & (m["bow_heave_max_operation"] <= b)).values
            pair = cal.isel(msi_limit=i, bow_heave_limit=j)
            hs = ((m["hs_max_sail_out"] <= float(pair["hs_sail_out_limit"]))
                  & (m["hs_max_operation"] <= float(pair["hs_site_limit"]))).values
            assert shown[k] == pytest.approx(100 * (motion | hs).mean(), abs=1e-9)
            assert data["true_positive"][k] == pytest.approx(100 * (motion & hs).mean(),
                                                             abs=1e-9)
            k += 1
    assert len(fig.legend[0].items) == 3  # true positive, false positive, false negative


def test_figure12_draws_the_monthly_rates_in_percent():
    m = _maxima()
    monthly = compare.monthly_rates(m, msi_limit=25.0, bow_heave_limit=0.6,
                                    hs_sail_out_limit=1.2, hs_site_limit=1.4)
    fig = plots.monthly_bars(monthly)
    data = _data(fig, "motions").data
    assert list(fig.x_range.factors) == ["2018-10", "2018-11"]
    np.testing.assert_allclose(data["motions"], 100 * monthly["success_rate_motion"].values)
    np.testing.assert_allclose(data["hs_thresholds"], 100 * monthly["success_rate_hs"].values)
    assert (fig.y_range.start, fig.y_range.end) == (0, 100)


def test_an_ensemble_draws_one_point_per_departure_and_none_without_members():
    prob = compare.probability_of_success(_members())
    plot = plots.ProbabilityPlot()
    assert "no ensemble members" in plot.figure.title.text
    assert len(plot.source.data["probability"]) == 0
    plot.update(prob)
    values = plot.source.data["probability"]
    assert len(values) == 8 and ((values >= 0) & (values <= 100)).all()
    np.testing.assert_allclose(values, 100 * _members()["feasible"].mean("member").values)
    assert "(5 members)" in plot.figure.title.text
    points = [r for r in plot.figure.renderers if type(r.glyph).__name__ == "Scatter"]
    assert len(points) == 1 and points[0].data_source is plot.source
    x = plot.figure.x_range
    assert x.start <= prob["departure"].values.min() and x.end >= prob["departure"].values.max()
    plot.update(None)
    assert len(plot.source.data["departure"]) == 0 and "no ensemble" in plot.figure.title.text


def test_validation_scatter_leaves_out_unknown_windows_on_equal_axes():
    t = pd.date_range("2018-11-21 07:00", periods=4, freq="20min").values
    stats = xr.Dataset({"msi": ("window", [3.0, 5.0, 8.0, 9.0])}, coords={"time": ("window", t)})
    pred = xr.Dataset({"msi": ("window", [4.0, 5.0, 6.0, np.nan]),
                       "state_unknown": ("window", [False, False, False, True])})
    plot = plots.ValidationScatter("msi")
    assert len(plot.source.data["measured"]) == 0
    plot.update(stats, pred)
    data = plot.source.data
    np.testing.assert_array_equal(data["measured"], [3.0, 5.0, 8.0])
    np.testing.assert_array_equal(data["predicted"], [4.0, 5.0, 6.0])
    assert list(data["time"]) == ["2018-11-21 07:00", "2018-11-21 07:20", "2018-11-21 07:40"]
    fig = plot.figure
    assert (fig.x_range.start, fig.x_range.end) == (fig.y_range.start, fig.y_range.end)
    assert fig.x_range.end == pytest.approx(8.8)
    assert fig.xaxis[0].axis_label == "Measured [%]" and (fig.width, fig.height) == (440, 340)


def test_no_chart_zooms_on_the_wheel_until_picked():
    figs = [plots.comparison_bars(None), plots.monthly_bars(None), plots.probability_plot(None),
            plots.validation_scatter(None, None, "bow_heave")]
    for fig in figs:
        assert any(isinstance(t, WheelZoomTool) for t in fig.tools)
        assert fig.toolbar.active_scroll is None


class _Plan(param.Parameterized):
    """What the comparison view reads of a plan's state."""

    comparison = param.Dict(default={})


def test_the_comparison_view_updates_its_figures_in_place():
    """A new comparison replaces the figures' columns; the figures stay the same objects."""
    import panel as pn

    from owm_panel.app.views import ComparisonView

    plan = _Plan()
    view = ComparisonView(plan)
    boxes = [b for b in pn.panel(view).select(pn.Column)  # a figure's box carries its class
             if len(b) == 1 and isinstance(b[0], pn.pane.Bokeh)]
    panes = {c: b[0] for b in boxes for c in b.css_classes}
    before = {c: p.object for c, p in panes.items()}
    m = _maxima()
    cal = compare.calibrate(m, msi_limits=[25.0], bow_limits=[0.6])
    monthly = compare.monthly_rates(m, msi_limit=25.0, bow_heave_limit=0.6,
                                    hs_sail_out_limit=1.2, hs_site_limit=1.4)
    prob = compare.probability_of_success(_members())
    plan.comparison = {"calibration": cal, "monthly": monthly, "probability": prob}
    assert {c: p.object for c, p in panes.items()} == before
    assert list(panes["owm-figure11"].object.x_range.factors) == ["25% / 0.6 m"]
    assert list(panes["owm-figure12"].object.x_range.factors) == ["2018-10", "2018-11"]
    assert len(_data(panes["owm-probability"].object, "probability").data["probability"]) == 8
    plan.comparison = {}
    assert list(panes["owm-figure11"].object.x_range.factors) == ["no results"]
    assert len(_data(panes["owm-probability"].object, "probability").data["probability"]) == 0
