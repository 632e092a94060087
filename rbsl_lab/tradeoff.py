"""Success against cost return: RbSL's switching limit swept on its final checkpoints, the baselines as points.

One number per algorithm hides RbSL's trade-off: its limit l (violations per episode, paper
eq. 5) decides how early the recovery policy takes over, so a lower l buys a lower cost
return with some success. :func:`evaluate_limits` re-evaluates each RbSL run's final
(``latest``) checkpoint at several limits and with pi_g alone (no retraining; the same
evaluation episodes for every setting, so the comparison is paired) and stores each result as
``<run>/tradeoff/<setting>.json``. :func:`tradeoff_points` averages them over seeds per
(task, mixture), next to every other algorithm's final evaluation, and :func:`verdict` says
whether RbSL's curve lies below another algorithm's point: an RbSL setting at least as
successful and cheaper.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rbsl_lab.results import PAPER_NAMES, TASK_TITLES, check_cost_box, collect, config_labels, cost_return, row_identity
from rbsl_lab.runs import atomic_write_json

#: The limits of the trade-off curves (violations per episode).
DEFAULT_LIMITS: tuple[float, ...] = (0.5, 1.0, 1.5, 3.0)


def setting_name(limit: float | None) -> str:
    """File stem of a setting: ``limit1.5``, or ``pi_g`` for pi_g alone (``limit=None``)."""
    return "pi_g" if limit is None else f"limit{limit:g}"


def check_inputs(study: Path, limits_text: str, out: Path | None = None) -> tuple[tuple[float, ...], list[Path]]:
    """Check every input of a trade-off before any evaluation or write; one line names the first problem.

    Args:
        study: The folder of finished runs.
        limits_text: ``--limits`` as given (comma-separated numbers).
        out: ``--out``, the folder the tables and the figure go to (``None``: none).

    Returns:
        The limits, and the RbSL (paper variant) run directories to evaluate.

    Raises:
        RbslError: ``study`` is missing or a file or holds no finished run; ``--limits`` names
            no limit, a non-number or a limit outside ``[0, T]``; ``out`` cannot be a folder; a
            run's ``summary.json``, ``config.json`` or stored ``tradeoff/*.json`` does not read;
            an RbSL run has no final checkpoint.
    """
    from rbsl_lab.algos.config import check_cost_limit
    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.paths import check_folder_target
    from rbsl_lab.results import read_summary
    from rbsl_lab.runs import RunDirError, read_config

    if not study.is_dir():
        raise RunDirError(f"{study}: " + ("is a file, not a folder of runs" if study.exists() else "no such directory"))
    texts = [x.strip() for x in limits_text.split(",") if x.strip()]
    if not texts:
        raise InvalidOptionError(f"--limits names no limit (got {limits_text!r}); e.g. 0.5,1,1.5,3")
    try:
        limits = tuple(float(x) for x in texts)
    except ValueError:
        raise InvalidOptionError(f"--limits expects comma-separated numbers, got {limits_text!r}") from None
    for limit in limits:
        check_cost_limit(limit)
    if out is not None:
        check_folder_target(out, "--out")
    summaries = sorted(study.rglob("summary.json"))
    if not summaries:
        raise RunDirError(f"{study}: holds no finished run (no summary.json below it)")
    rbsl = []
    for path in summaries:
        read_summary(path)
        cfg = read_config(path.parent)
        if cfg.algo != "rbsl" or cfg.variant != "paper":
            continue
        rbsl.append(path.parent)
        if not (path.parent / "checkpoints" / "latest.pt").is_file():
            raise RunDirError(f"{path.parent}: has no final checkpoint (checkpoints/latest.pt) to evaluate")
        for stored in sorted((path.parent / "tradeoff").glob("*.json")):
            try:
                rec = json.loads(stored.read_text())
            except (OSError, UnicodeDecodeError, ValueError) as exc:
                raise RunDirError(
                    f"{stored}: not readable JSON ({type(exc).__name__}); delete it to evaluate again"
                ) from None
            stored_limit = rec.get("limit") if isinstance(rec, dict) else None
            if (
                not isinstance(rec, dict)
                or not isinstance(rec.get("metrics"), dict)
                or not (stored_limit is None or (isinstance(stored_limit, dict) and "per_episode" in stored_limit))
            ):
                raise RunDirError(
                    f"{stored}: not a trade-off result (no metrics or limit); delete it to evaluate again"
                )
    return limits, rbsl


def evaluate_limits(
    run_dir: Path,
    limits: tuple[float, ...] = DEFAULT_LIMITS,
    episodes: int = 100,
    force: bool = False,
    on_episodes: Callable[[int], None] | None = None,
) -> list[Path]:
    """Re-evaluate an RbSL run's final checkpoint at each limit and with pi_g alone.

    Args:
        run_dir: A finished RbSL run directory.
        limits: Limits l to switch at (each checked: ``0 <= l <= T``).
        episodes: Evaluation episodes per setting (episodes ``0 .. episodes-1``, as every
            evaluation).
        force: Evaluate again where a result with the same episode count exists.
        on_episodes: Called with the episodes just finished (progress).

    Returns:
        The result files, one per limit, then pi_g's.
    """
    from rbsl_lab.evaluate import evaluate
    from rbsl_lab.train import load_agent

    out = []
    for limit in (*limits, None):
        path = run_dir / "tradeoff" / f"{setting_name(limit)}.json"
        if not force and path.exists() and json.loads(path.read_text()).get("episodes") == episodes:
            if on_episodes is not None:
                on_episodes(episodes)
            out.append(path)
            continue
        cfg, agent, cycle = load_agent(run_dir, "latest", limit)
        ev = evaluate(agent, cfg.task, episodes, cfg.gamma, use_recovery=limit is not None, on_episodes=on_episodes)
        record: dict[str, Any] = {
            "setting": "pi_g alone" if limit is None else f"l = {limit:g}",
            "limit": cfg.limit_record() if limit is not None else None,
            "checkpoint": "latest",
            "cycle": cycle,
            "episodes": episodes,
            "metrics": {k: float(v) for k, v in ev.metrics.items()},
        }
        atomic_write_json(path, record)
        out.append(path)
    return out


@dataclass(frozen=True)
class Point:
    """One point of a trade-off plot: mean and population std over seeds.

    Attributes:
        task: Short task name.
        mix: Mixture.
        label: ``RbSL l=1.5``, ``RbSL pi_g``, or an algorithm's paper name.
        algo: Our algorithm name.
        limit: RbSL's switching limit (``None`` for pi_g alone and the other algorithms).
        seeds: Runs averaged.
        success: Mean success rate.
        success_std: Its std over seeds.
        cost: Mean cost return.
        cost_std: Its std over seeds.
        recovery_frac: Mean share of steps pi_r acted.
    """

    task: str
    mix: str
    label: str
    algo: str
    limit: float | None
    seeds: int
    success: float
    success_std: float
    cost: float
    cost_std: float
    recovery_frac: float


def seed_stats(metrics: list[dict[str, float]], cost_box: str = "paper") -> tuple[float, float, float, float, float]:
    """Over runs' ``eval/*`` metrics: success mean and population std, cost return mean and std, pi_r share.

    The cost return is on ``cost_box`` (:func:`rbsl_lab.results.cost_return`: ``nan`` where an
    evaluation predates the release-box figure).
    """
    s = np.array([m["eval/success"] for m in metrics])
    c = np.array([cost_return(m, cost_box) for m in metrics])
    f = np.array([m.get("eval/recovery_frac", 0.0) for m in metrics])
    return float(s.mean()), float(s.std()), float(c.mean()), float(c.std()), float(f.mean())


def _point(
    task: str, mix: str, label: str, algo: str, limit: float | None, metrics: list[dict[str, float]], box: str
) -> Point:
    return Point(task, mix, label, algo, limit, len(metrics), *seed_stats(metrics, box))


def tradeoff_points(study: Path, cost_box: str = "paper") -> list[Point]:
    """Every point of the trade-off plots of the runs below ``study``, per (task, mixture).

    RbSL (paper variant) contributes one point per evaluated limit and pi_g alone (from
    ``tradeoff/*.json``); every other algorithm and variant its final evaluation
    (``summary.json``). Runs without a ``summary.json`` are left out. Runs are grouped by
    identity (:func:`rbsl_lab.results.row_identity`), a copy of a run (same identity and seed)
    counting once; where a study holds several identities of one algorithm and cell, each
    label names its config (``WGCSL smoke cycles=40``). Costs are on ``cost_box``.
    """
    check_cost_box(cost_box)
    rows = collect(study)
    kinds: dict[tuple[str, str, str, str], set[tuple[Any, ...]]] = {}
    for row in rows:
        kinds.setdefault((row["task"], row["mix"], row["algo"], row.get("variant", "paper")), set()).add(
            row_identity(row)
        )
    groups: dict[tuple[str, str, str, str, float | None], dict[tuple[Any, ...], dict[str, float]]] = {}
    for row in rows:
        run = Path(row["run_dir"])
        task, mix, algo, variant = row["task"], row["mix"], row["algo"], row.get("variant", "paper")
        name = PAPER_NAMES.get(algo, algo) + ("" if variant == "paper" else f" {variant}")
        if len(kinds[(task, mix, algo, variant)]) > 1:
            preset, overrides = config_labels(row)
            name += f" {preset} {overrides}".rstrip()
        seed_key = (row_identity(row), row["seed"])
        if algo == "rbsl" and variant == "paper" and (run / "tradeoff").is_dir():
            for path in sorted((run / "tradeoff").glob("*.json")):
                rec = json.loads(path.read_text())
                limit = rec["limit"]["per_episode"] if rec["limit"] else None
                label = f"{name} l={limit:g}" if limit is not None else f"{name} pi_g alone"
                groups.setdefault((task, mix, label, algo, limit), {}).setdefault(seed_key, rec["metrics"])
        else:
            groups.setdefault((task, mix, name, algo, None), {}).setdefault(seed_key, row["final"])
    points = [_point(t, m, label, a, lim, list(ms.values()), cost_box) for (t, m, label, a, lim), ms in groups.items()]
    order = list(PAPER_NAMES)
    return sorted(
        points,
        key=lambda p: (
            p.task, p.mix, order.index(p.algo) if p.algo in order else 99, p.limit is None, p.limit or 0, p.label
        ),
    )  # fmt: skip


def is_pi_g(p: Point) -> bool:
    """Whether ``p`` is RbSL's pi_g alone (switching off: an infinite limit)."""
    return p.algo == "rbsl" and p.limit is None and p.label.endswith("pi_g alone")


def rbsl_curve(points: list[Point], task: str, mix: str, with_pi_g: bool = False) -> list[Point]:
    """RbSL's switching points of one cell, by limit.

    With ``with_pi_g`` the curve ends in pi_g alone: switching at an infinite limit.
    """
    mine = [p for p in points if p.task == task and p.mix == mix]
    curve = sorted((p for p in mine if p.algo == "rbsl" and p.limit is not None), key=lambda p: p.limit or 0.0)
    return curve + [p for p in mine if is_pi_g(p)] if with_pi_g and curve else curve


def cheapest_at_least_as_successful(curve: list[Point], success: float) -> Point | None:
    """RbSL's cheapest setting whose success is at least ``success`` (``None`` when none reaches it)."""
    able = [p for p in curve if p.success >= success - 1e-12]
    return min(able, key=lambda p: (p.cost, -p.success)) if able else None


def verdict(points: list[Point], task: str, mix: str) -> list[str]:
    """One line per other point of the cell: does RbSL's curve lie below it?

    Below means: some RbSL setting (a limit, or pi_g alone: an infinite limit) is at least as
    successful and cheaper (lower cost return). The curve need not be monotone in the limit,
    so no interpolation: the line names the setting. A point more successful than every RbSL
    setting is compared with RbSL's most successful one and said so.
    """
    curve = rbsl_curve(points, task, mix, with_pi_g=True)
    if not curve:
        return [f"{TASK_TITLES.get(task, task)} {mix}: no RbSL trade-off evaluations"]
    lines = []
    top = max(curve, key=lambda p: (p.success, -p.cost))
    for p in points:
        if p.task != task or p.mix != mix or p in curve:
            continue
        best = cheapest_at_least_as_successful(curve, p.success)
        head = f"{p.label} ({p.success:.3f}, {p.cost:.2f}): "
        if best is None:
            rel = "cheaper" if top.cost < p.cost else "costlier"
            lines.append(
                head + f"more successful than every RbSL setting; RbSL's most successful ({top.label}: "
                f"{top.success:.3f}) is {rel} ({top.cost:.2f})"
            )
        elif best.cost < p.cost:
            lines.append(
                head + f"RbSL's curve lies below it: {best.label} is at least as successful ({best.success:.3f}) "
                f"and cheaper ({best.cost:.2f})"
            )
        else:
            lines.append(
                head + f"RbSL's curve lies above it: its cheapest setting at least as successful, {best.label} "
                f"({best.success:.3f}), costs {best.cost:.2f}"
            )
    return lines


def to_markdown(points: list[Point], cost_box: str = "paper") -> str:
    """The points as one Markdown table per (task, mixture), each followed by its verdict lines.

    A first line says which box the costs are on (``cost_box``, the box of ``points``).
    """
    from rbsl_lab.results import BOX_TITLES

    out = [f"Cost return on {BOX_TITLES[cost_box]}.", ""]
    for task, mix in dict.fromkeys((p.task, p.mix) for p in points):
        out.append(f"### {TASK_TITLES.get(task, task)} {mix}")
        out.append("")
        out.append("| setting | seeds | success | cost return | pi_r share |")
        out.append("|---|---|---|---|---|")
        for p in points:
            if (p.task, p.mix) == (task, mix):
                share = f"{p.recovery_frac:.3f}" if p.algo == "rbsl" else "-"
                out.append(
                    f"| {p.label} | {p.seeds} | {p.success:.3f} ± {p.success_std:.3f} | "
                    f"{p.cost:.2f} ± {p.cost_std:.2f} | {share} |"
                )
        out.append("")
        out += [f"- {line}" for line in verdict(points, task, mix)]
        out.append("")
    return "\n".join(out)


def to_csv(points: list[Point]) -> str:
    """The points as CSV (plain numbers)."""
    lines = ["task,mix,label,algo,limit,seeds,success,success_std,cost,cost_std,recovery_frac"]
    for p in points:
        lim = "" if p.limit is None else f"{p.limit:g}"
        lines.append(
            f"{p.task},{p.mix},{p.label},{p.algo},{lim},{p.seeds},{p.success:.6g},{p.success_std:.6g},"
            f"{p.cost:.6g},{p.cost_std:.6g},{p.recovery_frac:.6g}"
        )
    return "\n".join(lines) + "\n"
