"""Results tables in the layout of the paper's Table I, with the paper's own numbers beside ours.

``collect(root)`` reads every finished run directory below ``root`` (its ``summary.json``);
``table(rows)`` groups them by task, mixture and algorithm and reports success rate and cost
return as mean +- std over seeds (population std, as the paper's table), from the final
evaluation by default or from the best one (``which="best"``, the release's optimistic choice).
"""

from __future__ import annotations

import csv
import json
import math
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
    """The ``summary.json`` of every finished run below ``root``, with ``run_dir`` and ``config``.

    ``config`` is the run's ``config.json`` as a dict (``None`` where there is none: a summary
    written by hand or copied alone), which :func:`row_identity` groups by.

    Raises:
        RunDirError: naming the first summary that does not parse or lacks what tables read, or
            the first ``config.json`` beside one that is not a valid run config.
    """
    rows = []
    for path in sorted(root.rglob("summary.json")):
        summary = read_summary(path)
        summary["run_dir"] = str(path.parent)
        summary["config"] = read_run_config(path.parent)
        rows.append(summary)
    return rows


def read_run_config(run_dir: Path) -> dict[str, Any] | None:
    """A run's ``config.json`` checked and as a dict, or ``None`` where the run has none.

    Raises:
        RunDirError: the file exists and is not a valid run config.
    """
    from rbsl_lab.runs import read_config

    if not (run_dir / "config.json").exists():
        return None
    return read_config(run_dir).to_dict()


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


#: The cost boxes a table can report (``--cost-box``): the paper's (section V-A) and the release's.
COST_BOXES: tuple[str, ...] = ("paper", "release")

#: How a table names each box.
BOX_TITLES: dict[str, str] = {
    "paper": "the paper's box (section V-A)",
    "release": "the release's box (the box of the paper's Table I)",
}


def check_cost_box(box: str) -> None:
    """Raise :class:`InvalidOptionError` unless ``box`` is one of :data:`COST_BOXES`."""
    if box not in COST_BOXES:
        from rbsl_lab.errors import InvalidOptionError

        raise InvalidOptionError(f"unknown cost box {box!r}; valid: {', '.join(COST_BOXES)}")


def other_box(box: str) -> str:
    """The box a table shows beside ``box``."""
    return "release" if box == "paper" else "paper"


def cost_return(metrics: dict[str, Any], box: str = "paper") -> float:
    """An evaluation's cost return on ``box``; ``nan`` where it was not measured on it.

    Evaluations made before both boxes were stored hold ``eval/cost_return`` alone: training
    evaluates on the paper's box, so that is the paper's; their release-box figure needs the
    episodes, which the published runs do not keep (a re-run).
    """
    value = metrics.get(f"eval/cost_return_{box}")
    if value is None and box == "paper":
        value = metrics.get("eval/cost_return")
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else float("nan")


@dataclass(frozen=True)
class Cell:
    """Our numbers for runs of one identity (:func:`rbsl_lab.algos.config.run_identity`).

    Attributes:
        task: Short task name.
        mix: Mixture.
        algo: Algorithm.
        variant: ``paper`` or ``release``.
        seeds: Seeds aggregated (one run each).
        success_mean: Mean success rate.
        success_std: Its std over seeds.
        cost_mean: Mean cost return on ``box``.
        cost_std: Its std over seeds.
        recovery_frac: Mean share of steps where the recovery policy acted.
        progress_mean: Mean ``eval/goal_progress`` (``nan`` for runs that predate it).
        preset: The runs' preset (``?`` where no ``config.json`` says).
        overrides: Their identity fields that differ from the preset and variant, as
            ``field=value`` pairs (:func:`rbsl_lab.algos.config.format_overrides`); ``config
            unknown`` where no ``config.json`` says.
        box: The cost box of ``cost_mean``.
        other_cost_mean: Mean cost return on the other box (``nan`` where a run lacks it).
        other_cost_std: Its std over seeds.
        runs: The run directories aggregated, one per seed.
        duplicates: ``(left out, used)`` run directories: a second copy of a run (same identity
            and seed) counts once.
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
    preset: str = "?"
    overrides: str = ""
    box: str = "paper"
    other_cost_mean: float = float("nan")
    other_cost_std: float = float("nan")
    runs: tuple[str, ...] = ()
    duplicates: tuple[tuple[str, str], ...] = ()

    @property
    def config_label(self) -> str:
        """The preset and the non-default fields: ``small``, ``smoke cycles=40``."""
        return f"{self.preset} {self.overrides}".strip()

    @property
    def other_box(self) -> str:
        """The box of ``other_cost_mean``."""
        return other_box(self.box)


#: What a run without a ``config.json`` (a summary written by hand) shows for its overrides.
UNKNOWN_CONFIG = "config unknown"


def row_identity(row: dict[str, Any]) -> tuple[Any, ...]:
    """The grouping key of one :func:`collect` row: its config's identity.

    A row without a config (``row["config"]`` missing or ``None``) is keyed by what its summary
    says (task, mixture, algorithm, variant, preset), marked as such, so it never joins a cell
    of runs whose config is known.
    """
    from rbsl_lab.algos.config import TrainConfig, run_identity

    config = row.get("config")
    if config is None:
        return (
            "summary only",
            row["task"],
            _mix_of(row),
            row["algo"],
            row.get("variant", "paper"),
            row.get("preset", "?"),
        )
    return run_identity(TrainConfig.from_dict(config))


def _mix_of(r: dict[str, Any]) -> str:  # runs written before mixtures had one spelling: 0.10-0.90
    from rbsl_lab.data.mixtures import normalize_mixture
    from rbsl_lab.errors import InvalidOptionError

    try:
        return normalize_mixture(str(r["mix"]))
    except InvalidOptionError:
        return str(r["mix"])


def config_labels(row: dict[str, Any]) -> tuple[str, str]:
    """A :func:`collect` row's preset and its overrides (:data:`UNKNOWN_CONFIG` without a config)."""
    from rbsl_lab.algos.config import TrainConfig, config_overrides, format_overrides

    config = row.get("config")
    if config is None:
        return str(row.get("preset", "?")), UNKNOWN_CONFIG
    cfg = TrainConfig.from_dict(config)
    return cfg.preset, format_overrides(config_overrides(cfg))


def filter_rows(rows: list[dict[str, Any]], where: list[str]) -> list[dict[str, Any]]:
    """The rows whose config matches every ``FIELD=VALUE`` of ``where`` (``rbsl-lab table --where``).

    A value is compared as the config field's type reads it (``cycles=40``, ``use_eps=false``,
    ``mix=0.50-0.50``); rows without a ``config.json`` never match.

    Raises:
        InvalidOptionError: a condition without ``=``, an unknown field or a value the field
            cannot take.
    """
    from rbsl_lab.algos.config_fields import FIELD_RULES, parse_value
    from rbsl_lab.errors import InvalidOptionError

    wanted: dict[str, Any] = {}
    for item in where:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise InvalidOptionError(f"--where {item!r}: expected FIELD=VALUE")
        if name not in FIELD_RULES:
            raise InvalidOptionError(f"--where {item!r}: unknown config field {name!r}")
        try:
            value = parse_value(name, text.strip())
        except InvalidOptionError as exc:
            raise InvalidOptionError(f"--where {item!r}: {exc}") from None
        wanted[name] = _mix_of({"mix": value}) if name == "mix" else value
    return [r for r in rows if r.get("config") is not None and all(r["config"].get(k) == v for k, v in wanted.items())]


def aggregate(rows: list[dict[str, Any]], which: str = "final", cost_box: str = "paper") -> list[Cell]:
    """Group run summaries into cells by identity (mean and population std over seeds).

    Runs are grouped by :func:`row_identity`: their whole config but the seed and the fields
    that cannot change a result. Two rows of one identity and seed are one run: the first by
    run directory is used, the other is listed in the cell's ``duplicates``.

    Args:
        rows: :func:`collect`'s rows.
        which: ``final`` or ``best`` (the best periodic evaluation).
        cost_box: The box of the cells' ``cost_mean`` (the other goes to ``other_cost_mean``).
    """
    check_cost_box(cost_box)
    groups: dict[tuple[Any, ...], dict[int, dict[str, Any]]] = {}
    duplicates: dict[tuple[Any, ...], list[tuple[str, str]]] = {}
    for r in sorted(rows, key=lambda r: str(r.get("run_dir", ""))):
        key = row_identity(r)
        seeds = groups.setdefault(key, {})
        if r["seed"] in seeds:
            duplicates.setdefault(key, []).append(
                (str(r.get("run_dir", "?")), str(seeds[r["seed"]].get("run_dir", "?")))
            )
            continue
        seeds[r["seed"]] = r
    cells = []
    for key, by_seed in groups.items():
        runs = [by_seed[s] for s in sorted(by_seed)]
        first = runs[0]
        metrics = [r["final"] if which == "final" else r["best"]["metrics"] for r in runs]
        s = np.array([m["eval/success"] for m in metrics])
        c = np.array([cost_return(m, cost_box) for m in metrics])
        o = np.array([cost_return(m, other_box(cost_box)) for m in metrics])
        rec = np.array([m["eval/recovery_frac"] for m in metrics])
        progress = np.array([m.get("eval/goal_progress", np.nan) for m in metrics])
        preset, overrides = config_labels(first)
        cells.append(
            Cell(
                first["task"],
                _mix_of(first),
                first["algo"],
                first.get("variant", "paper"),
                tuple(sorted(by_seed)),
                float(s.mean()),
                float(s.std()),
                float(c.mean()),
                float(c.std()),
                float(rec.mean()),
                float(progress.mean()),
                preset=preset,
                overrides=overrides,
                box=cost_box,
                other_cost_mean=float(o.mean()),
                other_cost_std=float(o.std()),
                runs=tuple(str(r.get("run_dir", "?")) for r in runs),
                duplicates=tuple(duplicates.get(key, ())),
            )
        )
    order = list(PAPER_NAMES)
    cells.sort(
        key=lambda c: (c.task, c.mix, order.index(c.algo), c.variant, PRESET_ORDER.get(c.preset, 9), c.overrides)
    )
    return cells


#: Presets in size order, for sorting cells.
PRESET_ORDER: dict[str, int] = {"smoke": 0, "tiny": 1, "small": 2, "paper": 3}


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


def spread(mean: float, std: float, seeds: int, digits: int, sep: str = " +-") -> str:
    """``mean +-std`` at ``digits`` decimals; the mean alone for one seed (no spread); ``-`` for nan."""
    if mean != mean:
        return "-"
    if seeds <= 1:
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f}{sep}{std:.{digits}f}"


def config_marks(cells: list[Cell]) -> tuple[list[str], list[str]]:
    """Each cell's config label with a note number, and the notes that go under a table.

    Cells of one preset without overrides are labelled by the preset alone (``small``); a cell
    with overrides gets ``small [1]``, note ``[1]`` listing its non-default fields (cells with
    the same overrides share a note). Duplicate runs get a note each.

    Returns:
        ``(labels, notes)``: one label per cell, and the note lines.
    """
    numbers: dict[str, int] = {}
    labels, notes = [], []
    for c in cells:
        if not c.overrides:
            labels.append(c.preset)
            continue
        if c.overrides not in numbers:
            numbers[c.overrides] = len(numbers) + 1
            notes.append(f"[{numbers[c.overrides]}] {c.overrides}")
        labels.append(f"{c.preset} [{numbers[c.overrides]}]")
    for c in cells:
        for left_out, used in c.duplicates:
            notes.append(f"duplicate run counted once: {left_out} has the config and seed of {used} (used)")
    if any(math.isnan(c.cost_mean) or math.isnan(c.other_cost_mean) for c in cells):
        notes.append(NOT_MEASURED)
    return labels, notes


#: The note under a table with a cost that was not measured on a box.
NOT_MEASURED = (
    "-: not measured on that box (runs from before evaluations stored both boxes; "
    "their episodes are not kept, so rescoring them takes a re-run)"
)


def box_line(box: str) -> str:
    """The line every table prints to say which box its costs are on."""
    return (
        f"cost return: violating steps per episode on {BOX_TITLES[box]}; "
        f"beside it the same episodes on {BOX_TITLES[other_box(box)]}"
    )


def format_table(cells: list[Cell], which: str = "final") -> str:
    """Cells in Table I's layout: ours (mean +- std over seeds) beside the paper's.

    Columns: the cell's identity (task, mixture, algorithm, variant, and ``config``: its preset,
    with a note number where it has non-default fields, the notes under the table), the seeds,
    success, the cost return on the cell's box and on the other one, the recovery policy's
    share of steps (``recovery``), ``eval/goal_progress`` (``progress``), and the paper's Table I.
    """
    paper = paper_table()
    box = cells[0].box if cells else "paper"
    labels, notes = config_marks(cells)
    width = max([6, *(len(x) + 1 for x in labels)])
    head = (
        f"{'task':<22}{'mix':<9}{'algo':<7}{'variant':<9}{'config':<{width}}{'seeds':>6}"
        f"{'success':>16}{'cost ' + box:>16}{'cost ' + other_box(box):>16}{'recovery':>10}{'progress':>10}"
        f"   {'paper success':>13}{'paper cost':>16}"
    )
    lines = [
        f"{which} evaluation" + (" (best periodic: optimistic, as the release reports)" if which == "best" else ""),
        box_line(box),
        head,
    ]
    for c, label in zip(cells, labels, strict=True):
        p = paper.get((c.task, c.mix, c.algo)) if c.variant == "paper" else None
        ps = f"{p.success:>13.3f}{p.cost:>9.3f} +-{p.cost_std:.3f}" if p else f"{'-':>13}{'-':>16}"
        n = len(c.seeds)
        lines.append(
            f"{TASK_TITLES[c.task]:<22}{c.mix:<9}{c.algo:<7}{c.variant:<9}{label:<{width}}{n:>6}"
            f"{spread(c.success_mean, c.success_std, n, 3):>16}{spread(c.cost_mean, c.cost_std, n, 2):>16}"
            f"{spread(c.other_cost_mean, c.other_cost_std, n, 2):>16}"
            f"{c.recovery_frac:>10.3f}{c.progress_mean:>10.3f}   {ps}"
        )
    return "\n".join(lines + notes + [COLUMN_LEGEND])


#: The line under :func:`format_table` that says what its less obvious columns hold.
COLUMN_LEGEND = (
    "recovery: share of steps where RbSL's recovery policy acted; progress: mean share of the start-to-goal "
    "distance covered (1 = on the goal)"
)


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
    from rbsl_lab.algos.config import config_overrides, format_overrides
    from rbsl_lab.runs import read_config

    cfg = read_config(run_dir)
    head = f"{run_dir}: {cfg.algo} {cfg.task} {cfg.mix} seed {cfg.seed} ({cfg.preset}, {cfg.variant})"
    overrides = format_overrides(config_overrides(cfg))
    if overrides:
        head += " with " + overrides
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
