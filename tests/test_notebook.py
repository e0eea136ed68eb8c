"""The tutorial (``docs/tutorial.md``, a jupytext Markdown notebook) runs as written: every
cell executed in a real Jupyter kernel, no cell raising."""

from __future__ import annotations

from pathlib import Path

import pytest

TUTORIAL = Path(__file__).parent.parent / "docs" / "tutorial.md"


def test_the_tutorial_notebook_runs(tmp_path):
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    notebook = jupytext.read(TUTORIAL)
    client = nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    code = [cell for cell in notebook.cells if cell.cell_type == "code"]
    assert len(code) >= 8
    printed = "".join(output.get("text", "") for cell in code for output in cell.outputs)
    assert "ticks, released at tick" in printed and "won " in printed
    assert "genes" in printed and "(80,)" in printed
    assert any("image/png" in output.get("data", {}) for cell in code for output in
               cell.outputs)  # the fitness plot
