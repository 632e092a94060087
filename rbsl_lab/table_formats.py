"""Table I over the finished runs under a root, as text, Markdown, CSV or LaTeX.

Used by ``rbsl-lab table --format`` and by the terminal app's summary screen and its exports.
The numbers come from ``rbsl_lab.results`` (``collect``,
``aggregate``, ``paper_table``): mean +- population std over seeds of the final (or best)
evaluation, the paper's numbers beside. Cells group runs of one identity
(:func:`rbsl_lab.algos.config.run_identity`); each shows its preset, and a note under the table
lists its non-default fields. Costs are on one box (``cost_box``: the paper's by default) with
the other box beside. Within each block of comparable cells (task, mixture, preset and
overrides) the best success and the lowest cost return are marked.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rbsl_lab.results import (
    PAPER_NAMES,
    TASK_TITLES,
    Cell,
    PaperCell,
    aggregate,
    box_line,
    collect,
    config_marks,
    filter_rows,
    format_table,
    other_box,
    paper_table,
    read_run_config,
    spread,
)


def headers(box: str = "paper") -> tuple[str, ...]:
    """The column names of :meth:`SummaryRow.texts` for costs on ``box``."""
    return (
        "task", "mix", "algo", "variant", "config", "seeds", "success", f"cost ({box} box)",
        f"cost ({other_box(box)} box)", "pi_r share", "paper succ.", "paper cost",
    )  # fmt: skip


#: :func:`headers` of the paper's box (the default).
HEADERS: tuple[str, ...] = headers("paper")


@dataclass(frozen=True)
class SummaryRow:
    """One cell of Table I with its marks.

    Attributes:
        cell: Our numbers.
        paper: The paper's (``None`` where the paper has no such cell, e.g. the release variant).
        best_success: Highest mean success of its block: the cells of one task, mixture, preset
            and overrides (ties all marked; a block of one cell marks nothing).
        lowest_cost: Lowest mean cost return of its block.
        config: The cell's preset, with its note number where it has overrides
            (:func:`rbsl_lab.results.config_marks`).
    """

    cell: Cell
    paper: PaperCell | None
    best_success: bool
    lowest_cost: bool
    config: str = ""

    def texts(self) -> tuple[str, ...]:
        """The row as display strings (marks not included), in :func:`headers`' order.

        One seed shows its number alone (no spread); a cost not measured on a box shows ``-``.
        """
        c, p = self.cell, self.paper
        n = len(c.seeds)
        return (
            TASK_TITLES.get(c.task, c.task),
            c.mix,
            PAPER_NAMES.get(c.algo, c.algo),
            c.variant,
            self.config or c.config_label,
            str(n),
            spread(c.success_mean, c.success_std, n, 3, " ± "),
            spread(c.cost_mean, c.cost_std, n, 2, " ± "),
            spread(c.other_cost_mean, c.other_cost_std, n, 2, " ± "),
            f"{c.recovery_frac:.3f}" if c.algo == "rbsl" else "-",
            f"{p.success:.3f}" if p else "-",
            f"{p.cost:.3f} ± {p.cost_std:.3f}" if p else "-",
        )

    @property
    def block(self) -> tuple[str, str, str, str]:
        """The cells this one is compared with for the marks: task, mixture, preset, overrides."""
        c = self.cell
        return (c.task, c.mix, c.preset, c.overrides)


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
            config = read_run_config(path.parent)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            problems.append(f"{path}: unreadable ({type(exc).__name__})")
            continue
        summary["run_dir"] = str(path.parent)
        summary["config"] = config
        rows.append(summary)
    return rows, problems


def summary_rows(root: Path, which: str = "final", cost_box: str = "paper") -> list[SummaryRow]:
    """Table I's rows over the finished runs below ``root`` (``which``: ``final`` or ``best``).

    Unreadable summaries are left out (see :func:`finished_runs`); ``cost_box`` is the box of
    the cost column (the other box beside).
    """
    return marked_rows(aggregate(finished_runs(root)[0], which, cost_box))


def marked_rows(cells: list[Cell]) -> list[SummaryRow]:
    """Cells as Table I rows, the paper's numbers beside and each block's best marked."""
    paper = paper_table()
    labels, _ = config_marks(cells)
    best_s: dict[tuple[str, str, str, str], float] = {}
    low_c: dict[tuple[str, str, str, str], float] = {}
    size: dict[tuple[str, str, str, str], int] = {}
    for c in cells:
        k = (c.task, c.mix, c.preset, c.overrides)
        best_s[k] = max(best_s.get(k, -1.0), c.success_mean)
        if c.cost_mean == c.cost_mean:
            low_c[k] = min(low_c.get(k, float("inf")), c.cost_mean)
        size[k] = size.get(k, 0) + 1
    rows = []
    for c, label in zip(cells, labels, strict=True):
        k = (c.task, c.mix, c.preset, c.overrides)
        rows.append(
            SummaryRow(
                c,
                paper.get((c.task, c.mix, c.algo)) if c.variant == "paper" else None,
                size[k] > 1 and c.success_mean == best_s[k],
                size[k] > 1 and c.cost_mean == low_c.get(k),
                label,
            )
        )
    return rows


def notes(rows: list[SummaryRow]) -> list[str]:
    """The lines under a table: each note number's overrides, and duplicate runs."""
    return config_marks([r.cell for r in rows])[1]


def _box(rows: list[SummaryRow]) -> str:
    return rows[0].cell.box if rows else "paper"


def title(which: str) -> str:
    """What the table reports: the final evaluation, or the best periodic one (labelled optimistic)."""
    if which == "best":
        return "best periodic evaluation (highest success, then lowest cost: optimistic, as the release reports)"
    return "final evaluation"


def to_markdown(rows: list[SummaryRow], which: str) -> str:
    """Rows as a Markdown table (best success and lowest cost in bold), headed by :func:`title`."""
    head = headers(_box(rows))
    lines = [
        f"Table I layout, {title(which)}; mean ± std over seeds (one seed: its number); "
        "**bold**: best success / lowest cost among cells of one task, mixture and config",
        "",
        box_line(_box(rows)) + ".",
        "",
    ]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join("---" for _ in head) + "|")
    for r in rows:
        t = list(r.texts())
        if r.best_success:
            t[6] = f"**{t[6]}**"
        if r.lowest_cost:
            t[7] = f"**{t[7]}**"
        lines.append("| " + " | ".join(t) + " |")
    extra = notes(rows)
    if extra:
        lines.append("")
        lines += [f"- {line}" for line in extra]
    return "\n".join(lines) + "\n"


def to_csv(rows: list[SummaryRow], which: str) -> str:
    """Rows as CSV with plain numbers (one column per statistic)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        ["evaluation", "task", "mix", "algo", "variant", "preset", "overrides", "seeds", "success_mean",
         "success_std", "cost_box", "cost_mean", "cost_std", "other_box", "other_cost_mean", "other_cost_std",
         "recovery_frac", "best_success", "lowest_cost", "paper_success", "paper_cost", "paper_cost_std",
         "duplicates_left_out"]
    )  # fmt: skip

    def num(x: float) -> str:
        return "" if x != x else f"{x:.6g}"

    for r in rows:
        c, p = r.cell, r.paper
        w.writerow(
            [which, c.task, c.mix, c.algo, c.variant, c.preset, c.overrides, " ".join(map(str, c.seeds)),
             num(c.success_mean), num(c.success_std), c.box, num(c.cost_mean), num(c.cost_std), c.other_box,
             num(c.other_cost_mean), num(c.other_cost_std), num(c.recovery_frac), int(r.best_success),
             int(r.lowest_cost), p.success if p else "", p.cost if p else "", p.cost_std if p else "",
             " ".join(d for d, _ in c.duplicates)]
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
    bold. Variants other than ``paper`` get their own columns (``RbSL release``), and so does
    each config (``RbSL smoke [1]``, the note under the table listing its overrides).
    """
    columns: list[tuple[str, str, str]] = []
    for r in rows:
        key = (r.cell.algo, r.cell.variant, r.config)
        if key not in columns:
            columns.append(key)
    order = list(PAPER_NAMES)
    columns.sort(key=lambda k: (order.index(k[0]) if k[0] in order else len(order), k[1] != "paper", k[1]))
    lines_by_cell: dict[tuple[str, str], dict[tuple[str, str, str], SummaryRow]] = {}
    for r in rows:
        lines_by_cell.setdefault((r.cell.task, r.cell.mix), {})[(r.cell.algo, r.cell.variant, r.config)] = r

    several = len({k[2] for k in columns}) > 1  # name the config only where the table holds several

    def name(key: tuple[str, str, str]) -> str:
        algo, variant, config = key
        label = PAPER_NAMES.get(algo, algo)
        parts = (label, "" if variant == "paper" else variant, config if several else "")
        return _tex(" ".join(x for x in parts if x))

    out = [
        f"% Table I layout, {title(which)}; mean $\\pm$ std over seeds; (paper's number); "
        "bold: best success / lowest cost",
        f"% {box_line(_box(rows))}: success & cost ({_box(rows)} box) & cost ({other_box(_box(rows))} box)",
        "\\begin{tabular}{ll" + "rrr" * len(columns) + "}",
        "\\toprule",
        " & & " + " & ".join(f"\\multicolumn{{3}}{{c}}{{{name(k)}}}" for k in columns) + " \\\\",
        "task & mix & "
        + " & ".join(f"success & cost ({_box(rows)}) & cost ({other_box(_box(rows))})" for _ in columns)
        + " \\\\",
        "\\midrule",
    ]
    for (task, mix), cells in lines_by_cell.items():
        parts = [_tex(TASK_TITLES.get(task, task)), _tex(mix)]
        for k in columns:
            got = cells.get(k)
            if got is None:
                parts += ["--", "--", "--"]
                continue
            c, p = got.cell, got.paper
            n = len(c.seeds)
            succ = spread(c.success_mean, c.success_std, n, 3, " $\\pm$ ")
            cost = spread(c.cost_mean, c.cost_std, n, 2, " $\\pm$ ").replace("-", "--")
            other = spread(c.other_cost_mean, c.other_cost_std, n, 2, " $\\pm$ ").replace("-", "--")
            if got.best_success:
                succ = f"\\textbf{{{succ}}}"
            if got.lowest_cost:
                cost = f"\\textbf{{{cost}}}"
            if p is not None:
                succ += f" ({p.success:.3f})"
                cost += f" ({p.cost:.3f})"
            parts += [succ, cost, other]
        out.append(" & ".join(parts) + " \\\\")
    out.append("\\bottomrule")
    width = 2 + 3 * len(columns)
    out += [f"\\multicolumn{{{width}}}{{l}}{{\\footnotesize {_tex(line)}}} \\\\" for line in notes(rows)]
    out.append("\\end{tabular}")
    return "\n".join(out) + "\n"


def render_table(
    summaries: list[dict[str, Any]],
    fmt: str = "text",
    which: str = "final",
    cost_box: str = "paper",
    where: list[str] | None = None,
) -> str:
    """Table I over run summaries (:func:`rbsl_lab.results.collect`) in one of :data:`FORMATS`.

    ``text`` is :func:`rbsl_lab.results.format_table` (every column, the paper's numbers
    beside); ``markdown`` and ``csv`` are :func:`to_markdown` and :func:`to_csv`; ``latex`` is
    :func:`to_latex`. ``cost_box`` is the box of the cost column (the other beside it);
    ``where`` keeps the runs whose config matches every ``FIELD=VALUE``
    (:func:`rbsl_lab.results.filter_rows`).
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown table format {fmt!r}; valid: {', '.join(FORMATS)}")
    if where:
        summaries = filter_rows(summaries, where)
    cells = aggregate(summaries, which, cost_box)
    if fmt == "text":
        return format_table(cells, which) + "\n"
    rows = marked_rows(cells)
    return {"markdown": to_markdown, "csv": to_csv, "latex": to_latex}[fmt](rows, which)


def to_gap_markdown(rows: list[SummaryRow]) -> str:
    """Each cell's cost on both boxes beside the paper's Table I: how much of the gap the box explains.

    One line per cell that the paper's Table I has (the paper variant): our success, our cost
    return on the paper's box and on the release's box (the box Table I was measured on), the
    paper's success and cost, and our release-box cost as a multiple of the paper's. A cost not
    measured on a box (a run from before both boxes were stored) shows ``-``.

    Args:
        rows: :func:`summary_rows` (or :func:`marked_rows`) on either box.
    """
    lines = [
        "| cell | algorithm | config | seeds | success | cost, paper's box | cost, release's box "
        "| paper: success / cost | release-box cost / paper's |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        c, p = r.cell, r.paper
        if p is None:
            continue
        n = len(c.seeds)
        paper_box = (c.cost_mean, c.cost_std) if c.box == "paper" else (c.other_cost_mean, c.other_cost_std)
        release_box = (c.cost_mean, c.cost_std) if c.box == "release" else (c.other_cost_mean, c.other_cost_std)
        ratio = "-" if release_box[0] != release_box[0] or p.cost <= 0 else f"{release_box[0] / p.cost:.1f}x"
        lines.append(
            f"| {TASK_TITLES.get(c.task, c.task)} {c.mix} | {PAPER_NAMES.get(c.algo, c.algo)} | {r.config} | {n} "
            f"| {spread(c.success_mean, c.success_std, n, 3, ' ± ')} | {spread(*paper_box, n, 2, ' ± ')} "
            f"| {spread(*release_box, n, 2, ' ± ')} | {p.success:.3f} / {p.cost:.3f} | {ratio} |"
        )
    return "\n".join(lines) + "\n"
