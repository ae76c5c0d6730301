"""Panel views of a session's studies: speed adaptation (:class:`AdaptationView`), the choice
among candidate routes (:class:`RouteChoiceView`) and validation against a measured motion log
(:class:`ValidationView`); thin, like :mod:`owm_panel.app.views` (which re-exports them).
"""

from __future__ import annotations

import html

import panel as pn

from . import plots
from .panes import FigurePane
from .state import (
    MAX_LOG_BYTES,
    AdaptationState,
    PlanState,
    RouteChoiceState,
    ValidationState,
)

__all__ = ["AdaptationView", "RouteChoiceView", "ValidationView"]


def _share(x: float) -> str:
    return f"{100 * x:.0f} %"


class AdaptationView(pn.viewable.Viewer):
    """Speed-adaptation controls (on/off, MSI or MSDV, target, floor speed, transits), an
    Apply button that re-runs the trips, and the comparison with the planned speeds."""

    def __init__(self, state: PlanState, adaptation: AdaptationState, **params):
        super().__init__(**params)
        self.state, self.adaptation = state, adaptation
        ad, w = adaptation, pn.widgets
        self._button = w.Button(name="Apply and re-run", button_type="primary",
                                disabled=state.param.running, css_classes=["owm-adapt-apply"])
        self._button.on_click(self._on_apply)
        self._layout = pn.Card(
            pn.pane.Markdown("The skipper slows down (never below the floor) while the comfort "
                     "target would be exceeded; later arrivals mean later returns.",
                     margin=(0, 10)),
            w.Checkbox.from_param(ad.param.enabled, css_classes=["owm-adapt-enabled"]),
            w.Select.from_param(ad.param.measure, css_classes=["owm-adapt-measure"]),
            w.FloatInput.from_param(ad.param.target, css_classes=["owm-adapt-target"]),
            w.FloatInput.from_param(ad.param.floor_kn, css_classes=["owm-adapt-floor"]),
            w.CheckBoxGroup.from_param(ad.param.phases, inline=True,
                                       css_classes=["owm-adapt-phases"]),
            self._button,
            pn.pane.Markdown(pn.bind(self._text, ad.param.summary),
                     css_classes=["owm-adapt-summary"], sizing_mode="stretch_width"),
            title="Speed adaptation", sizing_mode="stretch_width", css_classes=["owm-adapt"])

    async def _on_apply(self, event):
        await self.adaptation.apply()

    @staticmethod
    def _text(summary):
        if not summary:
            return "Speed adaptation is off: the trips sail the planned speeds."
        s = summary
        over = (f"; **{s['over_time']}** adapted trip(s) back later than the time at sea "
                "allows (not feasible)" if s["over_time"] else "")
        return (f"**Adapted** ({html.escape(s['rule'])}) **vs planned speeds**, "
                f"{s['n']} departures: success **{_share(s['success'][0])}** vs "
                f"{_share(s['success'][1])}; feasible sail-out {_share(s['sail_out'][0])} vs "
                f"{_share(s['sail_out'][1])}; extra transit time mean "
                f"{s['extra_mean_min']:.1f} min, max {s['extra_max_min']:.1f} min{over}.")

    def __panel__(self):
        return self._layout


class RouteChoiceView(pn.viewable.Viewer):
    """Per departure the route chosen among the scenario's candidates
    (:func:`owm_panel.compare.route_choice`), how often each is chosen and the gain in success
    rate over the fixed route; says so plainly when the scenario has no alternatives."""

    def __init__(self, state: PlanState, routes: RouteChoiceState, **params):
        super().__init__(**params)
        self.state, self.routes = state, routes
        sc, w = state.scenario, pn.widgets
        self._button = w.Button(name="Compare routes", button_type="primary",
                                disabled=state.param.running, css_classes=["owm-routes-run"])
        self._button.on_click(self._on_run)
        self._table = w.Tabulator(routes.table(), show_index=False, disabled=True,
                                  layout="fit_data_table", pagination="local", page_size=20,
                                  css_classes=["owm-routes-table"])
        routes.param.watch(self._on_result, ["result"])
        available = pn.bind(lambda *_: routes.available, sc.param.route_alternatives)
        self._layout = pn.Column(
            pn.pane.Markdown(pn.bind(self._intro, sc.param.route_alternatives),
                     css_classes=["owm-routes-intro"], sizing_mode="stretch_width"),
            pn.Row(w.Select.from_param(routes.param.criterion, width=200), self._button,
                   visible=available),
            pn.pane.Markdown(pn.bind(self._note, routes.param.note), css_classes=[
                "owm-routes-note"]),
            pn.pane.Alert(routes.param.error, alert_type="danger",
                          visible=pn.bind(bool, routes.param.error),
                          css_classes=["owm-routes-error"], sizing_mode="stretch_width"),
            pn.pane.Markdown(pn.bind(self._summary, routes.param.result),
                     css_classes=["owm-routes-summary"], sizing_mode="stretch_width"),
            self._table, css_classes=["owm-routes"], sizing_mode="stretch_width")

    async def _on_run(self, event):
        await self.routes.run()

    def _on_result(self, *events):
        self._table.value = self.routes.table()

    @staticmethod
    def _intro(alternatives):
        if not alternatives:
            return ("### Route choice\nThis scenario has **no alternative routes** "
                    "(`route.alternatives` is empty): there is nothing to choose from. "
                    "`samples/horns_rev3_hindcast_route_choice.toml` has one.")
        return (f"### Route choice\nThe plan's route and {len(alternatives)} alternative(s) "
                "(dashed on the map); per departure the one with the gentlest sail-out among "
                "those that fit the time at sea is chosen.")

    @staticmethod
    def _note(note):
        return html.escape(note)

    def _summary(self, result):
        if result is None:
            return ""
        a = result.attrs
        counts = ", ".join(f"{html.escape(k)} {v}×" for k, v in self.routes.counts().items())
        return (f"Chosen ({html.escape(str(a['criterion']))}): {counts} of "
                f"{result.sizes['trip']} departures. Success rate with the choice "
                f"**{100 * float(a['success_rate_choice']):.1f} %**, on the fixed route "
                f"{100 * float(a['success_rate_fixed']):.1f} %: gain "
                f"**{100 * self.routes.gain():+.1f} points**.")

    def __panel__(self):
        return self._layout


class ValidationView(pn.viewable.Viewer):
    """Upload a measured motion log (CSV or NMEA text) and compare it with the predictions of
    the current scenario: bias, rmse, scatter index, correlation, the go/no-go confusion and
    predicted-vs-measured scatter plots."""

    def __init__(self, state: PlanState, validation: ValidationState, **params):
        super().__init__(**params)
        self.state, self.validation = state, validation
        va, w = validation, pn.widgets
        self._upload = w.FileInput(accept=".csv,.txt,.nmea,.log", multiple=False,
                                   css_classes=["owm-log-upload"],
                                   description=f"A motion log (≤ {MAX_LOG_BYTES // 2**20} MB): "
                                               "CSV or NMEA $PASHR + $GPGGA + $GPZDA")
        self._upload.param.watch(self._on_upload, ["value"])
        self._scatters = [plots.ValidationScatter(q) for q in ("bow_heave", "msi")]
        self._drawn = None  # the (stats, predicted) the plots show
        va.param.watch(self._on_result, ["result"])
        self._layout = pn.Column(
            pn.pane.Markdown(
                "### Validation against measured motions\nUpload a motion log: "
                "`time,lon,lat,heave_m,roll_deg,pitch_deg` CSV (heave up, roll starboard "
                "down, pitch bow down) or NMEA text. It is cut into windows and each window's "
                "measured bow heave and MSI are compared with the tool's prediction at its "
                "time, place, course and speed, with the current scenario's data and vessel.",
                sizing_mode="stretch_width"),
            pn.Row(self._upload, w.Select.from_param(va.param.window, width=160)),
            pn.Row(w.FloatInput.from_param(va.param.sensor_x, width=200),
                   w.FloatInput.from_param(va.param.sensor_y, width=200)),
            pn.pane.Alert(va.param.error, alert_type="danger",
                          visible=pn.bind(bool, va.param.error),
                          css_classes=["owm-log-error"], sizing_mode="stretch_width"),
            pn.pane.Markdown(pn.bind(self._text, va.param.result, va.param.log_name),
                     css_classes=["owm-validation-stats"], sizing_mode="stretch_width"),
            pn.Row(*(FigurePane(p.figure, css=f"owm-validation-{p.quantity}", stretch=False)
                     for p in self._scatters)),
            css_classes=["owm-validation"], sizing_mode="stretch_width")
        self._on_result()

    async def _on_upload(self, event):
        if event.new is not None:
            await self.validation.load(self._upload.filename, event.new)

    def _on_result(self, *events):
        result = self.validation.result or {}
        windows = (result.get("stats"), result.get("predicted"))
        if self._drawn is not None and all(a is b for a, b in zip(windows, self._drawn,
                                                                  strict=True)):
            return  # a limit changed: the same windows, judged anew
        self._drawn = windows
        with pn.io.hold():  # one message to the browser for both plots
            for scatter in self._scatters:
                scatter.update(*windows)

    @staticmethod
    def _text(result, name):
        if not result:
            return "No log compared yet."
        cmp = result["comparison"]
        rows = []
        for q, label_ in (("bow_heave", "Bow heave [m]"), ("msi", "MSI [%]"),
                          ("heave", "Heave [m]")):
            c = cmp[q]
            rows.append(f"| {label_} | {c['bias']:+.3f} | {c['rmse']:.3f} | "
                        f"{100 * c['scatter_index']:.1f} % | {c['correlation']:.2f} | {c['n']} |")
        d = cmp["decisions"]
        msi, bow = result["limits"]
        n = result["stats"].sizes["window"]
        return (f"**{html.escape(name)}**: {n} windows of {result['stats'].attrs['window']}\n\n"
                "| predicted − measured | bias | rmse | scatter index | r | n |\n"
                "|---|---|---|---|---|---|\n" + "\n".join(rows) + "\n\n"
                f"Go/no-go (MSI ≤ {msi:g} %, bow heave ≤ {bow:.2f} m), shares of the windows "
                f"with a known prediction: both go **{_share(d['true_positive'])}**, both no-go "
                f"**{_share(d['true_negative'])}**, predicted go but measured no-go "
                f"{_share(d['false_positive'])}, predicted no-go but measured go "
                f"{_share(d['false_negative'])}.")

    def __panel__(self):
        return self._layout
