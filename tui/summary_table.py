"""Table I over the finished runs under a root, for the summary screen and its exports.

Pure Python (no Textual). The numbers come from ``rbsl_lab.results`` (``collect``,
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

from rbsl_lab.results import PAPER_NAMES, TASK_TITLES, Cell, PaperCell, aggregate, collect, paper_table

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
    cells = aggregate(finished_runs(root)[0], which)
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
