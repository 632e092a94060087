"""What an instructor takes away from a grading run: a table, JSON, a CSV gradebook, feedback files.

Every format states the seed of the random cases and whether student code was sandboxed, shows
``flagged`` exercises (a function that reached into ``rbsl_lab`` while it was called) and
``missing`` ones (never silently dropped).

The gradebook (:func:`format_gradebook`) is one row per student: ``student``, one column per
exercise holding its points (1 pass, 0 fail or missing), ``total``, ``max``, then ``missing``
and ``flagged`` (``;``-separated ``exercise: why``), ``seed`` and ``sandbox``. It is plain
RFC 4180 CSV with a header row, so a spreadsheet opens it and an LMS gradebook import can map
``student`` to its login column and ``total`` (or each exercise) to a grade item.
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

from rbsl_lab.exercises.grading import Grade, Report

_MARK = {"pass": "pass", "fail": "FAIL", "missing": "miss"}


def _students(report: Report) -> list[str]:
    return list(dict.fromkeys(g.student for g in report.grades))


def _columns(report: Report) -> list[str]:
    cols = list(report.exercises)
    cols += [e for e in dict.fromkeys(g.exercise for g in report.grades) if e not in cols and e != "?"]
    return cols


def _cell(report: Report) -> dict[tuple[str, str], Grade]:
    return {(g.student, g.exercise): g for g in report.grades if g.exercise != "?"}


def header_lines(report: Report) -> list[str]:
    """The lines every human-readable output starts with: seed, mode, containment."""
    mode = "every cell (--run-all)" if report.run_all else "exercise and import cells"
    return [f"graded {mode}; random cases from seed {report.seed}", report.containment]


def format_table(report: Report) -> str:
    """A student x exercise table (pass, FAIL, miss; ``*`` = flagged), then failures, flags, missing."""
    students = _students(report)
    cols = _columns(report)
    cell = _cell(report)
    width = max([len("student"), *map(len, students)])
    lines = [*header_lines(report), ""]
    lines.append("student".ljust(width) + "  " + "  ".join(c.ljust(5) for c in cols) + "  points")
    for s in students:
        marks = []
        for c in cols:
            g = cell.get((s, c))
            mark = "-" if g is None else _MARK.get(g.status, g.status) + ("*" if g.flag else "")
            marks.append(mark.ljust(max(5, len(c))))
        points = sum(g.points for g in report.grades if g.student == s)
        total = sum(1 for c in cols if (s, c) in cell)
        lines.append(s.ljust(width) + "  " + "  ".join(marks) + f"  {points}/{total}")
    sections: tuple[tuple[str, list[Grade], Callable[[Grade], str]], ...] = (
        ("failures", [g for g in report.grades if g.status == "fail"], lambda g: g.reason),
        ("flagged (may still pass; you decide)", [g for g in report.grades if g.flag], lambda g: "flagged: " + g.flag),
        ("missing", [g for g in report.grades if g.status == "missing"], lambda g: g.reason),
    )
    for title, rows, text in sections:
        if rows:
            lines += ["", f"{title}:"]
            lines += [f"  {g.student} / {g.notebook or '-'} / {g.exercise}: {text(g)}" for g in rows]
    return "\n".join(lines)


def format_json(report: Report) -> str:
    """The run as JSON: ``seed``, ``sandboxed``, ``run_all``, ``exercises`` and one object per grade."""
    return json.dumps(
        {
            "seed": report.seed,
            "sandboxed": report.sandboxed,
            "containment": report.containment,
            "run_all": report.run_all,
            "exercises": report.exercises,
            "grades": [asdict(g) for g in report.grades],
        },
        indent=2,
    )


def format_gradebook(report: Report) -> str:
    """The CSV gradebook: one row per student (see the module's docstring for the columns)."""
    cols = _columns(report)
    cell = _cell(report)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["student", *cols, "total", "max", "missing", "flagged", "seed", "sandbox"])
    for s in _students(report):
        mine = [cell[s, c] for c in cols if (s, c) in cell]
        w.writerow(
            [
                s,
                *[str(cell[s, c].points) if (s, c) in cell else "" for c in cols],
                sum(g.points for g in mine),
                len(mine),
                "; ".join(f"{g.exercise}: {g.reason}" for g in mine if g.status == "missing"),
                "; ".join(f"{g.exercise}: {g.flag}" for g in mine if g.flag),
                report.seed,
                "bubblewrap" if report.sandboxed else "NONE (--no-sandbox)",
            ]
        )
    return buf.getvalue()


def _safe_name(student: str) -> str:
    name = re.sub(r"[^A-Za-z0-9._-]+", "_", student).strip("._") or "student"
    return name[:100]


def feedback_markdown(report: Report, student: str) -> str:
    """One student's feedback: each exercise's outcome, a failing case with its reason and hint."""
    rows = [g for g in report.grades if g.student == student]
    points = sum(g.points for g in rows)
    scored = sum(1 for g in rows if g.exercise != "?")
    lines = [f"# Feedback for {student}", "", f"{points} of {scored} exercises pass.", ""]
    lines += [f"_{line}_  " for line in header_lines(report)]
    for g in rows:
        title = "a file that is not a course notebook" if g.exercise == "?" else f"`{g.exercise}`"
        lines += ["", f"## {title} ({g.notebook or 'no notebook'}): {g.status}"]
        if g.flag:
            lines += ["", f"**flagged**: {g.flag} (your function reached into the library; your instructor decides)"]
        if g.status == "pass":
            continue
        lines += ["", g.reason]
        if g.detail:
            lines += ["", "```", g.detail, "```"]
        elif g.hint:
            lines += ["", f"hint: {g.hint}"]
    return "\n".join(lines) + "\n"


def write_feedback(report: Report, folder: Path) -> list[Path]:
    """Write ``<student>.md`` for every student into ``folder`` (made if missing); the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    used: set[str] = set()
    for student in _students(report):
        name = _safe_name(student)
        while name in used:
            name += "_"
        used.add(name)
        path = folder / f"{name}.md"
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(feedback_markdown(report, student), encoding="utf-8")
        tmp.replace(path)
        written.append(path)
    return written
