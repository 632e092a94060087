"""The course notebooks: committed clean, every section present, each runs in fast mode without errors or warnings."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import nbformat
import pytest

from rbsl_lab.exercises import EXERCISES
from rbsl_lab.exercises.notebooks import BEGIN, END, notebooks_dir

NOTEBOOKS = sorted(notebooks_dir().glob("*.ipynb"))
SECTIONS = ("## The claim", "## Imports", "## The equation", "## See it", "## Vary it", "## Exercise", "## Summary")


def execute(path: Path, cwd: Path | None = None) -> Any:
    from nbclient import NotebookClient

    nb = nbformat.read(str(path), as_version=4)
    env = dict(os.environ, RBSL_LAB_FAST="1", RBSL_LAB_NO_WIDGETS="1")
    NotebookClient(
        nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(cwd or path.parent)}}
    ).execute(env=env)
    return nb


def test_notebooks_exist_in_reading_order() -> None:
    stems = [p.stem for p in NOTEBOOKS]
    assert stems[:3] == ["00_tour", "01_data", "02_relabeling"]
    assert stems == sorted(stems)
    for stem in stems:
        assert stem[:2].isdigit() and stem[2] == "_"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs_and_with_every_section(path: Path) -> None:
    nb = nbformat.read(str(path), as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"cell {i + 1} holds outputs"
            assert cell.execution_count is None, f"cell {i + 1} has an execution count"
    headings = [
        line for c in nb.cells if c.cell_type == "markdown" for line in c.source.splitlines() if line.startswith("## ")
    ]
    positions = [next((i for i, h in enumerate(headings) if h.startswith(s)), -1) for s in SECTIONS]
    assert -1 not in positions, f"missing sections: {[s for s, p in zip(SECTIONS, positions, strict=True) if p < 0]}"
    assert positions == sorted(positions), "sections out of order"
    assert nb.metadata["rbsl_lab"]["notebook"] == path.stem
    # Every exercise of the notebook is defined between solution markers and checked.
    code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    for name in (e.name for e in EXERCISES.values() if e.notebook == path.stem):
        assert f"def {name}(" in code and f"check({name})" in code
    assert code.count(BEGIN) == code.count(END) >= 1


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_runs_in_fast_mode_without_errors_or_warnings(path: Path) -> None:
    nb = execute(path)  # raises CellExecutionError on any cell error
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            assert out.output_type != "error", f"cell {i + 1}: {out.get('ename')}"
            if out.output_type == "stream":
                assert out.name != "stderr", f"cell {i + 1} wrote to stderr: {out.text[:300]}"
                assert "Warning" not in out.text, f"cell {i + 1}: {out.text[:300]}"
    checks = [o.text for c in nb.cells for o in c.get("outputs", []) if o.output_type == "stream" and "✓" in o.text]
    n_ex = sum(1 for e in EXERCISES.values() if e.notebook == path.stem)
    assert len(checks) == n_ex, "every exercise's reference solution passes its check"
