"""The plan's one-page report: an HTML page that opens offline and prints on one A4 sheet.

The page holds the plan's title and inputs, the go/no-go of each day (the app's day lines, with
the site's local time beside UTC), the window grid (the seed's Figure 10) and the selected trip
(its title, its "why" and its bow-heave and MSI panels). It is laid out for A4 portrait
(``@page { size: A4 }``, a 190 mm column); on screen the Hs comparison follows, and is left out
of the print (``@media print``), as is the page's own Print button. The plots are Bokeh static
embeds, ``bokeh.embed.file_html`` with ``bokeh.resources.INLINE`` and a page template of its
own (only the BokehJS the figures need, inlined; no CDN, no script from the app's server):
they draw in a browser from the file alone and print as drawn.
"""

from __future__ import annotations

import html
import re

from .. import windows
from ..local_time import time_zone
from . import plots
from .state import PlanState
from .state.words import day_lines, site_zone, trip_title

__all__ = ["PAGE_WIDTH_PX", "PRINTED_DAYS", "PRINT_CSS", "build_report"]

#: Width of the printed column [CSS px]: 190 mm (A4's 210 mm less 10 mm margins) at 96 px/in.
PAGE_WIDTH_PX = 718
#: Days listed in the printed day table (a longer plan says how many more the CSV export has).
PRINTED_DAYS = 12

PRINT_CSS = """
@page { size: A4 portrait; margin: 10mm; }
body { font-family: sans-serif; font-size: 10pt; margin: 12px auto; width: 718px; color: #111; }
h1 { font-size: 15pt; margin: 0 0 4px 0; }
h2 { font-size: 11.5pt; margin: 8px 0 3px 0; }
p { margin: 2px 0; }
table { border-collapse: collapse; font-size: 8.5pt; }
td, th { border: 1px solid #999; padding: 1px 5px; text-align: left; vertical-align: top; }
.owm-days td { white-space: nowrap; }
.owm-print-button { font-size: 11pt; padding: 4px 14px; margin: 0 0 8px 0; }
.owm-note { font-size: 8pt; color: #444; }
@media print {
  body { margin: 0; width: 718px; }
  .owm-screen-only, .owm-print-button, .bk-toolbar, .bk-toolbar-box { display: none !important; }
  .owm-figure { break-inside: avoid; }
}
"""


#: Opened by the app's "Print / PDF" (a tab named ``owm-report``): the print dialog once every
#: plot is drawn (each figure is one BokehJS root view), once.
_PRINT_WHEN_DRAWN = """<script>
if (window.name === 'owm-report') {
  window.name = '';
  const wanted = document.querySelectorAll('.owm-figure').length;
  const wait = () => {
    const drawn = (window.Bokeh && Bokeh.index) ? Bokeh.index.roots.length : 0;
    if (drawn >= wanted) { requestAnimationFrame(() => setTimeout(() => window.print(), 100)); }
    else { setTimeout(wait, 100); }
  };
  if (document.readyState === 'complete') { wait(); }
  else { window.addEventListener('load', wait); }
}
</script>"""


def windows_figure(state):
    """The plan's weather windows in the form the page shows them: the grid at the departure
    hours, or the calendar of a plan longer than
    :data:`~owm_panel.app.plots.CALENDAR_AFTER_DAYS` days (182 day rows do not print)."""
    grid = state.results().grid
    if grid.sizes["date"] > plots.CALENDAR_AFTER_DAYS:
        return plots.window_calendar(state.evaluated)
    hours = sorted(float(h) for h in state.scenario.departure_hours)
    return plots.window_grid_plot(windows.departure_columns(grid, hours), height=330,
                                  zone=site_zone(state.scenario))


def _day_table(evaluated, zone: str) -> str:
    lines = day_lines(evaluated, zone=zone)
    rows = "".join(f"<tr><th>{html.escape(day)}</th><td>{html.escape(rest.strip())}</td></tr>"
                   for day, rest in (line.split(":", 1) for line in lines[:PRINTED_DAYS]))
    more = (f"<p class='owm-note'>… and {len(lines) - PRINTED_DAYS} more days (the departures "
            "table, CSV, lists every one).</p>" if len(lines) > PRINTED_DAYS else "")
    return f"<table class='owm-days'>{rows}</table>{more}"


def build_report(state: PlanState) -> str:
    """The plan's one-page report (see the module docstring) as HTML text.

    Raises :class:`~owm_panel.errors.ScenarioError` before the first results.
    """
    from bokeh.embed import file_html
    from bokeh.resources import INLINE

    res = state.results()
    sc, trips = res.scenario, res.trips
    i = min(state.selected_trip, trips.sizes["trip"] - 1)
    zone, how = time_zone(state.scenario)
    out, back = sc.routes()
    crit = sc.criteria()
    departure = trips["departure"].values[i]
    title = trip_title(departure, state.verdict or {}, zone)  # as the page says
    inputs = (
        "<table>"
        f"<tr><th>Period</th><td>{sc.start} – {sc.end}, departures "
        f"{', '.join(f'{h:g}' for h in sorted(sc.departure_hours))} h UTC; local time "
        f"{html.escape(zone)} ({html.escape(how)})</td></tr>"
        f"<tr><th>Route</th><td>{out.length / 1000:.1f} km out in {out.duration / 3600:.2f} h, "
        f"{back.length / 1000:.1f} km back in {back.duration / 3600:.2f} h; work "
        f"{sc.operation_hours:g} h</td></tr>"
        f"<tr><th>Criteria</th><td>MSI ≤ {crit.msi_sail_out_limit:g} % out, ≤ "
        f"{crit.msi_sail_in_limit:g} % back{'' if crit.require_sail_in else ' (not required)'}"
        f"; bow heave ≤ {crit.bow_heave_limit:.2f} m ({crit.rungs} rungs × "
        f"{crit.rung_spacing:.2f} m)</td></tr>"
        f"<tr><th>Engine</th><td>{sc.engine}, MSI measure {sc.msi_measure} at the "
        f"{sc.msi_point}, γ = {sc.gamma:g}, step {sc.time_step_s:g} s</td></tr></table>")

    figures = {}
    if res.grid is not None:
        figures["grid"] = windows_figure(state)
    trip_plot = plots.TripPlot(trips.isel(trip=i), state.verdict)
    for k, panel in enumerate(trip_plot.panels[:2]):  # bow heave and MSI, each its time axis
        panel.xaxis.visible = True
        panel.height = 175
        figures[f"trip{k}"] = panel
    for fig in figures.values():
        fig.update(sizing_mode="fixed", width=PAGE_WIDTH_PX, toolbar_location=None)
    cmp = state.comparison
    if cmp.get("calibration") is not None:
        figures["figure11"] = plots.comparison_bars(cmp["calibration"], width=PAGE_WIDTH_PX)
    if cmp.get("monthly") is not None:
        figures["figure12"] = plots.monthly_bars(cmp["monthly"], width=PAGE_WIDTH_PX)
    for key, fig in figures.items():
        fig.name = key  # the page template embeds each root by its name

    def figure(key):
        return [("html", "<div class='owm-figure'>"), ("root", key), ("html", "</div>")] if (
            key in figures) else []

    screen_only = ([("html", "<div class='owm-screen-only'><h2>Comparison with Hs "
                             "thresholds</h2>"), *figure("figure11"), *figure("figure12"),
                    ("html", "</div>")] if {"figure11", "figure12"} & set(figures) else [])
    parts = [
        ("html", "<button class='owm-print-button' onclick='window.print()'>Print / PDF</button>"
                 f"<h1>{html.escape(sc.title)}</h1><p>{html.escape(state.summary())}.</p>"
                 f"{inputs}<h2>Go / no-go per day</h2>{_day_table(trips, zone)}"
                 "<h2>Weather windows</h2>"), *figure("grid"),
        ("html", f"<h2 class='owm-report-trip'>{html.escape(title)}</h2>"
                 f"<p>{html.escape(state.why())}</p>"), *figure("trip0"), *figure("trip1"),
        ("html", "<p class='owm-note'>owm_panel report; times UTC, the site's local time "
                 "beside them. Synthetic sample data are labelled as such in their files.</p>"),
        *screen_only]
    # file_html bundles only the BokehJS the figures need, inlined (INLINE): no CDN
    text = file_html(list(figures.values()), resources=INLINE,
                     title=f"owm_panel report: {sc.title}", template=_PAGE,
                     template_variables={"parts": parts, "print_css": PRINT_CSS,
                                         "print_when_drawn": _PRINT_WHEN_DRAWN})
    # Everything is inlined: drop any script or stylesheet the page would fetch (a CDN link,
    # or one of the app's static route, which a file opened offline cannot reach).
    text = re.sub(r"<script[^>]+src=\"[^\"]*\"[^>]*>\s*</script>", "", text)
    return re.sub(r"<link[^>]+href=\"[^\"]*\"[^>]*>", "", text)


#: The page around the figures (Bokeh's file template extended; ``parts`` are HTML text or
#: the name of a figure to embed, in page order).
_PAGE = """
{% block postamble %}<style>{{ print_css }}</style>{% endblock %}
{% block contents %}
{% for kind, value in parts %}
{% if kind == "html" %}{{ value }}{% else %}{{ embed(roots[value]) }}{% endif %}
{% endfor %}
{% endblock %}
{% block inner_body %}{{ super() }}{{ print_when_drawn }}{% endblock %}
"""
