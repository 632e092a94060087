"""Results tables in the layout of the paper's Table I, with the paper's own numbers beside ours.

``collect(root)`` reads every finished run directory below ``root`` (its ``summary.json``);
``table(rows)`` groups them by task, mixture and algorithm and reports success rate and cost
return as mean +- std over seeds (population std, as the paper's table), from the final
evaluation by default or from the best one (``which="best"``, the release's optimistic choice).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

#: Our algorithm names -> the paper's column names.
PAPER_NAMES: dict[str, str] = {"amlag": "AM-lag", "gcsl": "GCSL", "wgcsl": "WGCSL", "gofar": "GoFAR", "rbsl": "RbSL"}
TASK_TITLES: dict[str, str] = {
    "reach": "ReachObstacle",
    "push": "PushObstacle",
    "pickandplace": "PickAndPlaceObstacle",
    "slide": "SlideObstacle",
}


@dataclass(frozen=True)
class PaperCell:
    """One algorithm's numbers in one Table I cell.

    Attributes:
        success: Success rate.
        cost: Cost return (mean).
        cost_std: Its standard deviation over the paper's 5 seeds.
    """

    success: float
    cost: float
    cost_std: float


def paper_table() -> dict[tuple[str, str, str], PaperCell]:
    """Table I of the paper: ``(task, mix, algo) -> PaperCell`` with our short names."""
    text = resources.files("rbsl_lab.reference").joinpath("paper_table1.csv").read_text()
    titles = {v: k for k, v in TASK_TITLES.items()}
    out: dict[tuple[str, str, str], PaperCell] = {}
    for row in csv.DictReader(text.splitlines()):
        for algo, name in PAPER_NAMES.items():
            out[(titles[row["task"]], row["expert_random"], algo)] = PaperCell(
                float(row[f"{name}_success"]), float(row[f"{name}_cost"]), float(row[f"{name}_cost_std"])
            )
    return out


def paper_cells() -> list[tuple[str, str]]:
    """The 14 (task, mixture) cells of the paper's Table I, in its order (short task names)."""
    cells = []
    for task, mix, _ in paper_table():
        if (task, mix) not in cells:
            cells.append((task, mix))
    return cells


def collect(root: Path) -> list[dict[str, Any]]:
    """The ``summary.json`` of every finished run below ``root`` (with its ``run_dir``).

    Raises:
        RunDirError: naming the first summary that does not parse or lacks what tables read.
    """
    rows = []
    for path in sorted(root.rglob("summary.json")):
        summary = read_summary(path)
        summary["run_dir"] = str(path.parent)
        rows.append(summary)
    return rows


#: The evaluation metrics a summary's ``final`` and ``best.metrics`` must hold (numbers).
SUMMARY_METRICS: tuple[str, ...] = ("eval/success", "eval/cost_return", "eval/recovery_frac")


def read_summary(path: Path) -> dict[str, Any]:
    """One run's ``summary.json``, checked for the fields :func:`aggregate` reads.

    Raises:
        RunDirError: naming the file and the first problem.
    """
    from rbsl_lab.runs import RunDirError

    try:
        summary = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{path}: not readable JSON ({type(exc).__name__})") from None

    def bad(problem: str) -> RunDirError:
        return RunDirError(f"{path}: not a run summary ({problem})")

    if not isinstance(summary, dict):
        raise bad("a JSON object is expected")
    if summary.get("task") not in TASK_TITLES:
        raise bad(f"task {summary.get('task')!r} is not one of {', '.join(TASK_TITLES)}")
    if summary.get("algo") not in PAPER_NAMES:
        raise bad(f"algo {summary.get('algo')!r} is not one of {', '.join(PAPER_NAMES)}")
    for key in ("mix", "variant"):
        if not isinstance(summary.get(key, "paper"), str):
            raise bad(f"{key} is not a string")
    if not isinstance(summary.get("mix"), str):
        raise bad("no mix")
    if not isinstance(summary.get("seed"), int) or isinstance(summary.get("seed"), bool):
        raise bad("seed is not a whole number")
    best = summary.get("best")
    for name, metrics in (
        ("final", summary.get("final")),
        ("best.metrics", best.get("metrics") if isinstance(best, dict) else None),
    ):
        if not isinstance(metrics, dict):
            raise bad(f"no {name}")
        for key in SUMMARY_METRICS:
            value = metrics.get(key)
            if not isinstance(value, int | float) or isinstance(value, bool) or value != value:
                raise bad(f"{name} lacks a number for {key}")
    return summary


@dataclass(frozen=True)
class Cell:
    """Our numbers for one (task, mixture, algorithm, variant).

    Attributes:
        task: Short task name.
        mix: Mixture.
        algo: Algorithm.
        variant: ``paper`` or ``release``.
        seeds: Seeds aggregated.
        success_mean: Mean success rate.
        success_std: Its std over seeds.
        cost_mean: Mean cost return.
        cost_std: Its std over seeds.
        recovery_frac: Mean share of steps where the recovery policy acted.
        progress_mean: Mean ``eval/goal_progress`` (``nan`` for runs that predate it).
    """

    task: str
    mix: str
    algo: str
    variant: str
    seeds: tuple[int, ...]
    success_mean: float
    success_std: float
    cost_mean: float
    cost_std: float
    recovery_frac: float
    progress_mean: float = float("nan")


def aggregate(rows: list[dict[str, Any]], which: str = "final") -> list[Cell]:
    """Group run summaries into cells (mean and population std over seeds)."""
    from rbsl_lab.data.mixtures import normalize_mixture
    from rbsl_lab.errors import InvalidOptionError

    def mix_of(r: dict[str, Any]) -> str:  # runs written before mixtures had one spelling: 0.10-0.90
        try:
            return normalize_mixture(str(r["mix"]))
        except InvalidOptionError:
            return str(r["mix"])

    groups: dict[tuple[str, str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["task"], mix_of(r), r["algo"], r.get("variant", "paper")), []).append(r)
    cells = []
    for (task, mix, algo, variant), runs in sorted(groups.items()):
        metrics = [r["final"] if which == "final" else r["best"]["metrics"] for r in runs]
        s = np.array([m["eval/success"] for m in metrics])
        c = np.array([m["eval/cost_return"] for m in metrics])
        rec = np.array([m["eval/recovery_frac"] for m in metrics])
        progress = np.array([m.get("eval/goal_progress", np.nan) for m in metrics])
        cells.append(
            Cell(
                task,
                mix,
                algo,
                variant,
                tuple(sorted(r["seed"] for r in runs)),
                float(s.mean()),
                float(s.std()),
                float(c.mean()),
                float(c.std()),
                float(rec.mean()),
                float(progress.mean()),
            )
        )
    return cells


def rbsl_evaluations(study: Path, which: str = "final") -> list[dict[str, float]]:
    """The final evaluations of the RbSL runs below ``study``, one per run, in run order.

    Args:
        study: A folder of run directories.
        which: ``final`` (the run's own final evaluation, ``summary.json``), or the name ``X`` of
            a re-evaluation saved as ``evals_readme_X.json`` (``rbsl-lab eval --json``).

    Returns:
        The ``eval/*`` metrics of each run's final checkpoint; empty when there are none.
    """
    out = []
    for run in sorted(study.glob("rbsl_*")):
        path = run / ("summary.json" if which == "final" else f"evals_readme_{which}.json")
        if path.exists():
            out.append(json.loads(path.read_text())["final"])
    return out


def format_table(cells: list[Cell], which: str = "final") -> str:
    """Cells in Table I's layout: ours (mean +- std over seeds) beside the paper's."""
    paper = paper_table()
    head = (
        f"{'task':<22}{'mix':<9}{'algo':<7}{'variant':<9}{'seeds':>6}"
        f"{'success':>16}{'cost return':>16}{'recovery':>10}{'progress':>10}   {'paper success':>13}{'paper cost':>16}"
    )
    lines = [
        f"{which} evaluation" + (" (best periodic: optimistic, as the release reports)" if which == "best" else ""),
        head,
    ]
    for c in cells:
        p = paper.get((c.task, c.mix, c.algo))
        ps = f"{p.success:>13.3f}{p.cost:>9.3f} +-{p.cost_std:.3f}" if p else f"{'-':>13}{'-':>16}"
        lines.append(
            f"{TASK_TITLES[c.task]:<22}{c.mix:<9}{c.algo:<7}{c.variant:<9}{len(c.seeds):>6}"
            f"{c.success_mean:>9.3f} +-{c.success_std:.3f}{c.cost_mean:>9.2f} +-{c.cost_std:.2f}"
            f"{c.recovery_frac:>10.3f}{c.progress_mean:>10.3f}   {ps}"
        )
    return "\n".join(lines)


#: The columns of :func:`format_curve`: metric key -> (header, format).
CURVE_COLUMNS: dict[str, tuple[str, str]] = {
    "eval/success": ("success", "{:.3f}"),
    "eval/goal_progress": ("progress", "{:.3f}"),
    "eval/cost_return": ("cost return", "{:.2f}"),
    "eval/discounted_return": ("disc. return", "{:.2f}"),
    "eval/recovery_frac": ("pi_r share", "{:.3f}"),
    "eval/q_c_mean": ("mean Q_C", "{:.3f}"),
    "eval/episodes": ("episodes", "{:.0f}"),
}


def learning_curve(run_dir: Path) -> list[dict[str, Any]]:
    """The evaluations of one run in training order: every periodic one, then the final.

    Args:
        run_dir: A run directory (finished or not).

    Returns:
        One dict per evaluation: ``kind`` (``eval`` or ``final``), ``cycle``, ``updates`` and the
        ``eval/*`` metrics (see ``rbsl_lab.runs``), read from ``metrics.jsonl``.

    Raises:
        RunDirError: ``run_dir`` is not a run directory.
    """
    from rbsl_lab.runs import read_config, read_metrics

    read_config(run_dir)  # a clear error for a directory that is not a run
    return [m for m in read_metrics(run_dir) if m["kind"] in ("eval", "final")]


def format_curve(run_dir: Path, points: list[dict[str, Any]]) -> str:
    """A fixed-width table of :func:`learning_curve`'s points, headed by the run's identity.

    The head names the fields that differ from the run's preset and variant (``--set``).
    Columns without meaning for the run's algorithm (pi_r share without RbSL, mean Q_C without a
    cost critic) are left out; a metric a point lacks (an older run) prints as ``-``.

    Args:
        run_dir: The run directory (for its config).
        points: Its evaluations, from :func:`learning_curve`.
    """
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.runs import read_config

    cfg = read_config(run_dir)
    head = f"{run_dir}: {cfg.algo} {cfg.task} {cfg.mix} seed {cfg.seed} ({cfg.preset}, {cfg.variant})"
    base = resolve_config(cfg.algo, cfg.task, cfg.mix, cfg.seed, cfg.preset, cfg.variant).to_dict()
    overrides = [f"{k}={v}" for k, v in cfg.to_dict().items() if base[k] != v]
    if overrides:
        head += " with " + " ".join(overrides)
    if not points:
        return head + "\n  no evaluation yet"
    absent = {"eval/recovery_frac"} if cfg.algo != "rbsl" else set()  # no pi_r
    absent |= {"eval/q_c_mean"} if cfg.algo not in ("rbsl", "amlag") else set()  # no Q_C
    cols = [k for k in CURVE_COLUMNS if k not in absent and any(k in p for p in points)]
    lines = [head, f"  {'':6} {'cycle':>7} {'updates':>9} " + " ".join(f"{CURVE_COLUMNS[k][0]:>12}" for k in cols)]
    for p in points:
        cells = [CURVE_COLUMNS[k][1].format(p[k]) if isinstance(p.get(k), int | float) else "-" for k in cols]
        lines.append(
            f"  {p['kind']:6} {p['cycle']:>7} {p.get('updates', '-'):>9} " + " ".join(f"{c:>12}" for c in cells)
        )
    return "\n".join(lines)
