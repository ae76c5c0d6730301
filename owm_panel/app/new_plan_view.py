"""The data card's new plan (:class:`NewPlanView`) and its markers on the map
(:func:`picked_points`): files, a port and a site clicked on the map, and "New plan"."""

from __future__ import annotations

import io

import panel as pn

from .state.data import MAX_DATA_UPLOAD_BYTES
from .state.new_plan import NewPlanState, parse_point

__all__ = ["NewPlanView", "picked_points"]


def picked_points(port: str, site: str) -> list[tuple[float, float, str]]:
    """The new plan's port and site as typed or clicked (those that parse): (lon, lat, place)
    rows for their rings on the map (:func:`~owm_panel.app.plots.new_plan_columns`)."""
    rows = []
    for place, text in (("new port", port), ("new site", site)):
        try:
            rows.append((*parse_point(text, place), place))
        except ValueError:
            continue
    return rows


class NewPlanView(pn.viewable.Viewer):
    """Metocean file(s) (chosen or uploaded), port and site (typed, or clicked on the map with
    "A click on the map sets"), vessel, bathymetry or constant depth, the "New plan" button,
    the findings, the one-line error and the TOML download."""

    def __init__(self, new_plan: NewPlanState, **params):
        super().__init__(**params)
        self.new_plan = np_ = new_plan
        w = pn.widgets
        upload = w.FileInput(accept=".csv,.nc", multiple=False, css_classes=["owm-new-upload"],
                             description=f"A metocean file (≤ {MAX_DATA_UPLOAD_BYTES // 1024} "
                                         "kB), kept for this session only")
        upload.param.watch(self._on_upload, ["value"])
        self._upload = upload
        button = w.Button(name="New plan", button_type="primary", css_classes=["owm-new-plan"],
                          disabled=np_.param.making)
        button.on_click(self._on_make)
        download = w.FileDownload(callback=lambda: io.BytesIO(np_.download()),
                                  filename=pn.bind(lambda *_: np_.filename(), np_.param.text),
                                  label="Download the new plan (TOML)",
                                  visible=pn.bind(bool, np_.param.text),
                                  css_classes=["owm-new-download"],
                                  sizing_mode="stretch_width")
        self._layout = pn.Card(
            pn.pane.Markdown("A plan from a metocean file, a port and a site, as `owm-panel "
                             "new` makes it: choose the file(s) or upload one, click the port "
                             "and then the site on the map (or type lon,lat), press New plan.",
                             margin=(0, 10)),
            w.MultiSelect.from_param(np_.param.metocean_files, size=3,
                                     css_classes=["owm-new-metocean"]),
            pn.pane.Markdown("Or upload a metocean file:", margin=(0, 10)), upload,
            w.RadioButtonGroup.from_param(np_.param.pick, css_classes=["owm-new-pick"]),
            w.TextInput.from_param(np_.param.port, css_classes=["owm-new-port"]),
            w.TextInput.from_param(np_.param.site, css_classes=["owm-new-site"]),
            w.Select.from_param(np_.param.vessel_file),
            w.Select.from_param(np_.param.bathymetry_file),
            w.FloatInput.from_param(np_.param.depth, step=1.0),
            button,
            pn.pane.Alert(np_.param.error, alert_type="danger", css_classes=["owm-new-error"],
                          visible=pn.bind(bool, np_.param.error), sizing_mode="stretch_width"),
            pn.pane.Markdown(pn.bind(self._findings, np_.param.findings),
                             css_classes=["owm-new-findings"], sizing_mode="stretch_width"),
            download,
            title="New plan", collapsed=True, sizing_mode="stretch_width",
            css_classes=["owm-new-card"])

    @staticmethod
    def _findings(findings):
        return "\n".join(f"- {line}" for line in findings)

    def _on_upload(self, event):
        if event.new is not None:
            self.new_plan.upload(self._upload.filename, event.new)

    async def _on_make(self, event):
        await self.new_plan.make_and_run()

    def __panel__(self):
        return self._layout
