"""Table I over the finished runs under a root, as text, Markdown, CSV or LaTeX.

Used by ``rbsl-lab table --format`` and by the terminal app's summary screen and its exports.
The numbers come from ``rbsl_lab.results`` (``collect``,
``aggregate``, ``paper_table``): mean +- population std over seeds of the final (or best)
evaluation, the paper's numbers beside. Within each (task, mixture) block the best success and
the lowest cost return are marked.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rbsl_lab.results import PAPER_NAMES, TASK_TITLES, Cell, PaperCell, aggregate, collect, format_table, paper_table

HEADERS: tuple[str, ...] = (
    "task", "mix", "algo", "variant", "seeds", "success", "cost return", "pi_r share", "paper succ.", "paper cost",
)  # fmt: skip


@dataclass(frozen=True)
class SummaryRow:
    """One cell of Table I with its marks.

    Attributes:
        cell: Our numbers.
        paper: The paper's (``None`` where the paper has no such cell, e.g. the release variant).
        best_success: Highest mean success of its (task, mixture) block (ties all marked; a block
            of one cell marks nothing).
        lowest_cost: Lowest mean cost return of its block.
    """

    cell: Cell
    paper: PaperCell | None
    best_success: bool
    lowest_cost: bool

    def texts(self) -> tuple[str, ...]:
        """The row as display strings (marks not included)."""
        c, p = self.cell, self.paper
        return (
            TASK_TITLES.get(c.task, c.task),
            c.mix,
            PAPER_NAMES.get(c.algo, c.algo),
            c.variant,
            str(len(c.seeds)),
            f"{c.success_mean:.3f} ± {c.success_std:.3f}",
            f"{c.cost_mean:.2f} ± {c.cost_std:.2f}",
            f"{c.recovery_frac:.3f}" if c.algo == "rbsl" else "-",
            f"{p.success:.3f}" if p else "-",
            f"{p.cost:.3f} ± {p.cost_std:.3f}" if p else "-",
        )


#: The metrics ``rbsl_lab.results.aggregate`` reads from each summary.
_AGGREGATED = ("eval/success", "eval/cost_return", "eval/recovery_frac")


def finished_runs(root: Path) -> tuple[list[dict[str, Any]], list[str]]:
    """``rbsl_lab.results.collect``'s rows, minus the ``summary.json`` files that do not parse.

    Returns:
        ``(rows, problems)``: the readable summaries, and one line per unreadable one.
    """
    if not root.is_dir():
        return [], []
    try:
        return collect(root), []
    except (OSError, ValueError):
        pass
    rows, problems = [], []
    for path in sorted(root.rglob("summary.json")):
        try:
            summary = json.loads(path.read_text())
            for metrics in (summary["final"], summary["best"]["metrics"]):  # what aggregate reads
                if not all(isinstance(metrics[k], int | float) for k in _AGGREGATED):
                    raise TypeError("not a number")
        except (OSError, ValueError, KeyError, TypeError) as exc:
            problems.append(f"{path}: unreadable ({type(exc).__name__})")
            continue
        summary["run_dir"] = str(path.parent)
        rows.append(summary)
    return rows, problems


def summary_rows(root: Path, which: str = "final") -> list[SummaryRow]:
    """Table I's rows over the finished runs below ``root`` (``which``: ``final`` or ``best``).

    Unreadable summaries are left out (see :func:`finished_runs`).
    """
    return marked_rows(aggregate(finished_runs(root)[0], which))


def marked_rows(cells: list[Cell]) -> list[SummaryRow]:
    """Cells as Table I rows, the paper's numbers beside and each block's best marked."""
    paper = paper_table()
    best_s: dict[tuple[str, str], float] = {}
    low_c: dict[tuple[str, str], float] = {}
    size: dict[tuple[str, str], int] = {}
    for c in cells:
        k = (c.task, c.mix)
        best_s[k] = max(best_s.get(k, -1.0), c.success_mean)
        low_c[k] = min(low_c.get(k, float("inf")), c.cost_mean)
        size[k] = size.get(k, 0) + 1
    return [
        SummaryRow(
            c,
            paper.get((c.task, c.mix, c.algo)) if c.variant == "paper" else None,
            size[(c.task, c.mix)] > 1 and c.success_mean == best_s[(c.task, c.mix)],
            size[(c.task, c.mix)] > 1 and c.cost_mean == low_c[(c.task, c.mix)],
        )
        for c in cells
    ]


def title(which: str) -> str:
    """What the table reports: the final evaluation, or the best periodic one (labelled optimistic)."""
    if which == "best":
        return "best periodic evaluation (highest success, then lowest cost: optimistic, as the release reports)"
    return "final evaluation"


def to_markdown(rows: list[SummaryRow], which: str) -> str:
    """Rows as a Markdown table (best success and lowest cost in bold), headed by :func:`title`."""
    lines = [f"Table I layout, {title(which)}; mean ± std over seeds; **bold**: best success / lowest cost", ""]
    lines.append("| " + " | ".join(HEADERS) + " |")
    lines.append("|" + "|".join("---" for _ in HEADERS) + "|")
    for r in rows:
        t = list(r.texts())
        if r.best_success:
            t[5] = f"**{t[5]}**"
        if r.lowest_cost:
            t[6] = f"**{t[6]}**"
        lines.append("| " + " | ".join(t) + " |")
    return "\n".join(lines) + "\n"


def to_csv(rows: list[SummaryRow], which: str) -> str:
    """Rows as CSV with plain numbers (one column per statistic)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        ["evaluation", "task", "mix", "algo", "variant", "seeds", "success_mean", "success_std", "cost_mean",
         "cost_std", "recovery_frac", "best_success", "lowest_cost", "paper_success", "paper_cost", "paper_cost_std"]
    )  # fmt: skip
    for r in rows:
        c, p = r.cell, r.paper
        w.writerow(
            [which, c.task, c.mix, c.algo, c.variant, " ".join(map(str, c.seeds)), f"{c.success_mean:.6g}",
             f"{c.success_std:.6g}", f"{c.cost_mean:.6g}", f"{c.cost_std:.6g}", f"{c.recovery_frac:.6g}",
             int(r.best_success), int(r.lowest_cost), p.success if p else "", p.cost if p else "",
             p.cost_std if p else ""]
        )  # fmt: skip
    return buf.getvalue()


#: ``rbsl-lab table --format`` choices.
FORMATS: tuple[str, ...] = ("text", "markdown", "csv", "latex")

_LATEX_ESCAPES = {"&": r"\&", "%": r"\%", "_": r"\_", "#": r"\#", "$": r"\$", "{": r"\{", "}": r"\}"}


def _tex(text: str) -> str:
    return "".join(_LATEX_ESCAPES.get(ch, ch) for ch in text)


def to_latex(rows: list[SummaryRow], which: str) -> str:
    """Rows in the paper's Table I layout as a LaTeX ``tabular`` (booktabs).

    One line per (task, mixture) and, for each algorithm present, two columns: success rate and
    cost return (mean and population std over seeds); the paper's number follows in
    parentheses where the paper has that cell. Best success and lowest cost of each line are in
    bold. Variants other than ``paper`` get their own columns (``RbSL release``).
    """
    columns: list[tuple[str, str]] = []
    for r in rows:
        key = (r.cell.algo, r.cell.variant)
        if key not in columns:
            columns.append(key)
    order = list(PAPER_NAMES)
    columns.sort(key=lambda k: (order.index(k[0]) if k[0] in order else len(order), k[1] != "paper", k[1]))
    lines_by_cell: dict[tuple[str, str], dict[tuple[str, str], SummaryRow]] = {}
    for r in rows:
        lines_by_cell.setdefault((r.cell.task, r.cell.mix), {})[(r.cell.algo, r.cell.variant)] = r

    def name(key: tuple[str, str]) -> str:
        algo, variant = key
        label = PAPER_NAMES.get(algo, algo)
        return _tex(label if variant == "paper" else f"{label} {variant}")

    out = [
        f"% Table I layout, {title(which)}; mean $\\pm$ std over seeds; (paper's number); "
        "bold: best success / lowest cost",
        "\\begin{tabular}{ll" + "rr" * len(columns) + "}",
        "\\toprule",
        " & & " + " & ".join(f"\\multicolumn{{2}}{{c}}{{{name(k)}}}" for k in columns) + " \\\\",
        "task & mix & " + " & ".join("success & cost" for _ in columns) + " \\\\",
        "\\midrule",
    ]
    for (task, mix), cells in lines_by_cell.items():
        parts = [_tex(TASK_TITLES.get(task, task)), _tex(mix)]
        for k in columns:
            got = cells.get(k)
            if got is None:
                parts += ["--", "--"]
                continue
            c, p = got.cell, got.paper
            succ = f"{c.success_mean:.3f} $\\pm$ {c.success_std:.3f}"
            cost = f"{c.cost_mean:.2f} $\\pm$ {c.cost_std:.2f}"
            if got.best_success:
                succ = f"\\textbf{{{succ}}}"
            if got.lowest_cost:
                cost = f"\\textbf{{{cost}}}"
            if p is not None:
                succ += f" ({p.success:.3f})"
                cost += f" ({p.cost:.3f})"
            parts += [succ, cost]
        out.append(" & ".join(parts) + " \\\\")
    out += ["\\bottomrule", "\\end{tabular}"]
    return "\n".join(out) + "\n"


def render_table(summaries: list[dict[str, Any]], fmt: str = "text", which: str = "final") -> str:
    """Table I over run summaries (:func:`rbsl_lab.results.collect`) in one of :data:`FORMATS`.

    ``text`` is :func:`rbsl_lab.results.format_table` (every column, the paper's numbers
    beside); ``markdown`` and ``csv`` are :func:`to_markdown` and :func:`to_csv`; ``latex`` is
    :func:`to_latex`.
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown table format {fmt!r}; valid: {', '.join(FORMATS)}")
    cells = aggregate(summaries, which)
    if fmt == "text":
        return format_table(cells, which) + "\n"
    rows = marked_rows(cells)
    return {"markdown": to_markdown, "csv": to_csv, "latex": to_latex}[fmt](rows, which)
