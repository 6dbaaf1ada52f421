"""The tutorials (docs/tutorials, MyST Markdown notebooks) run cell by cell in a real kernel."""

from __future__ import annotations

from pathlib import Path

import jupytext
import nbclient
import pytest

TUTORIALS = sorted(p for p in (Path(__file__).resolve().parent.parent / "docs" / "tutorials").glob("*.md")
                   if p.stem != "index")


def test_there_are_seven_tutorials():
    assert {p.stem for p in TUTORIALS} == {"walk", "reproduce", "passive_ankle", "continuation", "own_body",
                                           "double_support", "robot_library"}


@pytest.mark.slow
@pytest.mark.parametrize("path", TUTORIALS, ids=[p.stem for p in TUTORIALS])
def test_tutorial_runs(path, tmp_path):
    notebook = jupytext.read(path, fmt="md:myst")
    assert sum(cell.cell_type == "code" for cell in notebook.cells) >= 2
    client = nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError, naming the cell, on the first error
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any(o.get("output_type") == "stream" for o in outputs)
