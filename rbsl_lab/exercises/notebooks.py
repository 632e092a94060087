"""Student versions of the notebooks: solutions cut between nbgrader's markers.

A solution region is the lines from ``### BEGIN SOLUTION`` to ``### END SOLUTION`` (the
markers nbgrader uses, so a class on nbgrader can take the notebooks as they are). The
student version replaces each region by nbgrader's own stub at the marker's indentation::

    # YOUR CODE HERE
    raise NotImplementedError()

and drops every output. Notebooks are read and written with ``nbformat`` (JSON, no pickles);
writes are atomic.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

from rbsl_lab.errors import RbslError

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
STUB = ("# YOUR CODE HERE", "raise NotImplementedError()")


class NotebookError(RbslError, ValueError):
    """A notebook that cannot be read, a bad marker pair, or an output folder in the way."""


def notebooks_dir() -> Path:
    """The ``notebooks/`` folder of the source checkout (``$RBSL_LAB_NOTEBOOKS`` if set)."""
    env = os.environ.get("RBSL_LAB_NOTEBOOKS")
    if env:
        return Path(env)
    checkout = Path(__file__).resolve().parents[2] / "notebooks"
    return checkout if checkout.is_dir() else Path.cwd() / "notebooks"


def cut_solutions(source: str, where: str = "cell") -> str:
    """The cell source with every solution region replaced by the student stub.

    Args:
        source: A code cell's source.
        where: Named in the error of an unmatched marker.

    Returns:
        The student version of the source (unchanged if it has no markers).
    """
    out: list[str] = []
    inside = False
    for line in source.split("\n"):
        stripped = line.strip()
        if stripped == BEGIN:
            if inside:
                raise NotebookError(f"{where}: '{BEGIN}' inside another solution region")
            inside = True
            indent = line[: len(line) - len(line.lstrip())]
            out.extend(indent + s for s in STUB)
        elif stripped == END:
            if not inside:
                raise NotebookError(f"{where}: '{END}' without a '{BEGIN}'")
            inside = False
        elif not inside:
            out.append(line)
    if inside:
        raise NotebookError(f"{where}: '{BEGIN}' is never closed")
    return "\n".join(out)


def read_notebook(path: Path) -> Any:
    """A notebook read with nbformat (version 4); a :class:`NotebookError` if it is not one."""
    import nbformat

    try:
        return nbformat.read(str(path), as_version=4)
    except FileNotFoundError as exc:
        raise NotebookError(f"{path}: no such file") from exc
    except Exception as exc:
        raise NotebookError(f"{path}: not a notebook ({type(exc).__name__}: {str(exc).splitlines()[0][:120]})") from exc


def write_notebook(nb: Any, path: Path) -> None:
    """Write a notebook atomically (temp file + rename)."""
    import nbformat

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".ipynb.tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            nbformat.write(nb, f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def student_version(nb: Any, name: str = "notebook") -> Any:
    """A copy of ``nb`` with solutions cut and outputs and execution counts cleared."""
    import copy

    nb = copy.deepcopy(nb)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            cell.source = cut_solutions(cell.source, f"{name}, cell {i + 1}")
            cell.outputs = []
            cell.execution_count = None
    return nb


def export_student(source_dir: Path, out_dir: Path, force: bool = False) -> list[Path]:
    """Write the student version of every notebook of ``source_dir`` into ``out_dir``.

    Args:
        source_dir: Folder of reference notebooks (``*.ipynb``).
        out_dir: Destination; must not hold notebooks of the same names unless ``force``.
        force: Overwrite existing files.

    Returns:
        The paths written, in name order.
    """
    sources = sorted(source_dir.glob("*.ipynb"))
    if not sources:
        raise NotebookError(f"{source_dir}: no notebooks (*.ipynb) there")
    targets = [out_dir / p.name for p in sources]
    clash = [t for t in targets if t.exists()]
    if clash and not force:
        raise NotebookError(f"{clash[0]} exists (use --force to overwrite)")
    versions = [student_version(read_notebook(p), p.name) for p in sources]  # all checked before any write
    for nb, target in zip(versions, targets, strict=True):
        write_notebook(nb, target)
    return targets
