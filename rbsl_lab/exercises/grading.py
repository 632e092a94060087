"""Grade filled-in notebooks: execute each in a fresh kernel, check its exercises, tabulate.

Each notebook runs top to bottom in a new ``python3`` kernel (nbclient) with a per-cell
timeout and ``RBSL_LAB_FAST=1`` (unless ``fast=False``), in its own folder. A final cell added
by the grader runs :func:`~rbsl_lab.exercises.check.run_check` on the functions the notebook
defined (by the exercises' names) and prints one JSON line, so what a student prints cannot
pose as a result. A notebook that is not a notebook, raises in a cell, kills its kernel or runs
past the timeout fails each of its exercises with that reason; the grader goes on with the next.

The exercises a notebook is graded on are those of its ``metadata.rbsl_lab.notebook`` (set in
the course notebooks), else of its file stem. The student is the folder the notebook is in.
"""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from rbsl_lab.exercises.check import run_check
from rbsl_lab.exercises.notebooks import NotebookError, read_notebook
from rbsl_lab.exercises.registry import EXERCISES, notebook_exercises

MARKER = "RBSL_LAB_GRADE "
KNOWN_NOTEBOOKS: frozenset[str] = frozenset(e.notebook for e in EXERCISES.values())


@dataclass(frozen=True)
class Grade:
    """One student's result on one exercise (``status`` is ``"pass"`` or ``"fail"``)."""

    student: str
    notebook: str
    exercise: str
    status: str
    reason: str


def report_namespace(namespace: dict[str, Any], names: list[str]) -> None:
    """Check the functions ``names`` of a notebook's namespace and print one marked JSON line.

    Run by the grader's final cell; a missing function fails with "not defined".
    """
    out: dict[str, dict[str, str]] = {}
    for name in names:
        fn = namespace.get(name)
        if not callable(fn):
            out[name] = {"status": "fail", "reason": f"no function {name}() defined in the notebook"}
            continue
        res = run_check(fn, name)
        status = "pass" if res.passed else "fail"
        reason = "" if res.passed else ("not done" if res.status == "not done" else res.message.splitlines()[0])
        out[name] = {"status": status, "reason": reason}
    print(MARKER + json.dumps(out))


def _grader_cell(names: list[str]) -> Any:
    import nbformat

    src = f"from rbsl_lab.exercises.grading import report_namespace\nreport_namespace(globals(), {names!r})"
    return nbformat.v4.new_code_cell(src)


def _failed_cell(nb: Any) -> str:
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                return f"cell {i + 1} raised {out.get('ename')}: {str(out.get('evalue'))[:160]}"
    return "a cell raised an error"


def execute_for_grades(path: Path, names: list[str], cell_timeout: float, fast: bool) -> dict[str, dict[str, str]]:
    """Run one notebook with the grader's cell appended; ``{exercise: {status, reason}}``."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    def all_fail(reason: str) -> dict[str, dict[str, str]]:
        return {n: {"status": "fail", "reason": reason} for n in names}

    try:
        nb = read_notebook(path)
    except NotebookError as exc:
        return all_fail(str(exc).split(": ", 1)[-1])
    nb.cells.append(_grader_cell(names))
    env = dict(os.environ)
    env["RBSL_LAB_NO_WIDGETS"] = "1"  # no front end: widget callbacks run once, directly
    if fast:
        env["RBSL_LAB_FAST"] = "1"
    client = NotebookClient(
        nb,
        timeout=int(cell_timeout),
        kernel_name="python3",
        allow_errors=False,
        resources={"metadata": {"path": str(path.parent.resolve())}},
    )
    try:
        # The kernel's own log (a start-up notice about its TCP transport) would interleave with
        # the table; the grader reports every failure itself.
        client.execute(env=env, stderr=subprocess.DEVNULL)
    except CellTimeoutError:
        return all_fail(f"a cell ran past the {cell_timeout:g} s timeout (an endless loop?)")
    except DeadKernelError:
        return all_fail("the kernel died (out of memory, or the notebook exited)")
    except CellExecutionError:
        return all_fail(_failed_cell(nb))
    except Exception as exc:
        return all_fail(f"could not be executed ({type(exc).__name__}: {str(exc)[:160]})")
    for out in nb.cells[-1].get("outputs", []):
        if out.get("output_type") == "stream":
            for line in str(out.get("text", "")).splitlines():
                if line.startswith(MARKER):
                    result: dict[str, dict[str, str]] = json.loads(line[len(MARKER) :])
                    return result
    return all_fail("the grader's cell printed no result")


def notebook_paths(targets: Iterable[Path]) -> list[tuple[str, Path]]:
    """``(student, notebook path)`` for each file given, and each ``*.ipynb`` of each folder given."""
    found: list[tuple[str, Path]] = []
    for target in targets:
        if target.is_dir():
            found.extend((target.resolve().name, p) for p in sorted(target.glob("*.ipynb")))
        else:
            found.append((target.resolve().parent.name, target))
    return found


def _notebook_id(path: Path) -> str:
    try:
        nb = read_notebook(path)
    except NotebookError:
        return path.stem
    meta = nb.metadata.get("rbsl_lab", {})
    name = meta.get("notebook") if isinstance(meta, dict) else None
    return str(name) if name else path.stem


def grade(
    targets: Iterable[Path],
    cell_timeout: float = 120.0,
    fast: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[Grade]:
    """Grade notebooks (files, or folders of them: one folder per student).

    Args:
        targets: Notebook files or folders.
        cell_timeout: Seconds each cell may run.
        fast: Run in fast mode (``RBSL_LAB_FAST=1``).
        progress: Called with a line before each notebook runs.

    Returns:
        One :class:`Grade` per student, notebook and exercise; a file that is not one of the
        course notebooks gives one failing row (exercise ``"?"``).
    """
    grades: list[Grade] = []
    for student, path in notebook_paths(targets):
        nb_id = _notebook_id(path)
        names = notebook_exercises(nb_id)
        if not names:
            if nb_id not in KNOWN_NOTEBOOKS and not path.name[:2].isdigit():
                grades.append(Grade(student, path.name, "?", "fail", "not one of the course notebooks"))
            continue
        if progress is not None:
            progress(f"grading {student}/{path.name} ({len(names)} exercises)")
        results = execute_for_grades(path, names, cell_timeout, fast)
        for name in names:
            r = results.get(name, {"status": "fail", "reason": "no result"})
            grades.append(Grade(student, path.name, name, r["status"], r["reason"]))
    return grades


def format_table(grades: list[Grade]) -> str:
    """A student x exercise table of pass/FAIL, then each failure's reason."""
    students = list(dict.fromkeys(g.student for g in grades))
    exercises = [n for n in EXERCISES if any(g.exercise == n for g in grades)]
    exercises += [n for n in dict.fromkeys(g.exercise for g in grades) if n not in exercises]
    cell = {(g.student, g.exercise): g.status for g in grades}
    width = max([len("student"), *map(len, students)])
    head = "student".ljust(width) + "  " + "  ".join(exercises) + "  passed"
    lines = [head]
    for s in students:
        marks = [
            ("pass" if cell.get((s, e)) == "pass" else "FAIL" if (s, e) in cell else "-").ljust(len(e))
            for e in exercises
        ]
        n_pass = sum(1 for e in exercises if cell.get((s, e)) == "pass")
        n_all = sum(1 for e in exercises if (s, e) in cell)
        lines.append(s.ljust(width) + "  " + "  ".join(marks) + f"  {n_pass}/{n_all}")
    fails = [g for g in grades if g.status != "pass"]
    if fails:
        lines.append("")
        lines.append("failures:")
        lines.extend(f"  {g.student} / {g.notebook} / {g.exercise}: {g.reason}" for g in fails)
    return "\n".join(lines)


def format_json(grades: list[Grade]) -> str:
    """The grades as a JSON list of objects."""
    return json.dumps([asdict(g) for g in grades], indent=2)


def format_csv(grades: list[Grade]) -> str:
    """The grades as CSV: student, notebook, exercise, status, reason."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["student", "notebook", "exercise", "status", "reason"])
    for g in grades:
        w.writerow([g.student, g.notebook, g.exercise, g.status, g.reason])
    return buf.getvalue()
