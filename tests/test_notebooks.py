"""The notebooks run top to bottom, offline, and their own claims hold (issue 7).

Each notebook is executed in a fresh kernel with a temporary working folder (its exports land
there, never in the repository). Its last cell asserts what the notebook says about the
computed results, so a failure here means a statement in the notebook no longer holds.
"""

import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
NAMES = ("01_forecast_planning.ipynb", "02_hindcast_vs_hs_thresholds.ipynb",
         "03_teaching_workability.ipynb")
#: What a notebook loading Panel/Bokeh/HoloViews from a CDN would emit (app.md: inline only).
CDN = re.compile(r"cdn\.bokeh\.org|cdn\.holoviz\.org|unpkg\.com|cdn\.jsdelivr\.net/npm/@holoviz")


def _read(name):
    return nbformat.read(NOTEBOOKS / name, as_version=4)


@pytest.mark.parametrize("name", NAMES)
def test_notebook_is_stored_without_outputs(name):
    nb = _read(name)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, f"{name} has no code cell"
    assert all(c.outputs == [] and c.execution_count is None for c in code), (
        f"{name} is stored with outputs; strip them before committing")
    assert "assert" in code[-1].source, f"{name}: the last cell must assert the notebook's claims"


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_notebook_runs_and_its_claims_hold(name, tmp_path):
    nb = _read(name)
    # A cell error (including a failed claim in the last cell) raises CellExecutionError.
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    last = nb.cells[[i for i, c in enumerate(nb.cells) if c.cell_type == "code"][-1]]
    printed = "".join(o.get("text", "") for o in last.outputs if o.output_type == "stream")
    assert "all claims hold" in printed
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    blobs = "".join(str(v) for o in outputs for v in o.get("data", {}).values())
    assert not CDN.search(blobs), f"{name} loads JavaScript from a CDN; use inline resources"
    assert not list(NOTEBOOKS.glob("notebook_output")), "an export was written into the repository"
