"""The example notebook runs as a reader runs it: a real Jupyter kernel executes
examples/load-results.ipynb on the committed results and it draws its figure."""

from __future__ import annotations

import base64
import os

import pandas as pd
import pytest

from simkit import REPO

NOTEBOOK = REPO / "examples" / "load-results.ipynb"
PORTO_TABLES = REPO / "results" / "paper-porto" / "tables"


def test_the_example_notebook_loads_the_results_and_draws_a_figure(monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    # The kernel is a new process: it finds the project as a user's kernel would (PYTHONPATH).
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(REPO / "examples")}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    planned = len(pd.read_csv(PORTO_TABLES / "runs.csv"))
    distinct = len(list((PORTO_TABLES.parent / "runs").glob("*.json")))
    ue_rows = len(pd.read_csv(PORTO_TABLES / "ues.csv"))
    assert f"{planned} runs ({distinct} distinct ns-3 runs), {ue_rows} rows" in text, text
    images = [o["data"]["image/png"] for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 1 and len(base64.b64decode(images[0])) > 10_000, "the figure is drawn"
    tables = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert any("vtopa-airtime" in t for t in tables), "the per-position table of case A"
