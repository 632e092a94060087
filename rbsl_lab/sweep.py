"""Grids of training runs on a local process pool (one run per process, one torch thread each).

Every cell of ``algos x tasks x mixes x seeds`` becomes ``<out>/<algo>_<task>_<mix>_s<seed>``
(with ``_release`` appended for the release variant). Finished runs are skipped and unfinished
ones resumed, so a sweep can be stopped and started again; ``rbsl-lab table <out>`` then reports
the grid in Table I's layout.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rbsl_lab.algos.config import TrainConfig, resolve_config


@dataclass(frozen=True)
class SweepItem:
    """One run of a sweep.

    Attributes:
        cfg: Its resolved config.
        run_dir: Its run directory.
    """

    cfg: TrainConfig
    run_dir: Path


def _mixes_for(task: str, mixes: list[str]) -> list[str]:
    if mixes != ["paper"]:
        return mixes
    from rbsl_lab.envs.tasks import get_task
    from rbsl_lab.results import paper_cells

    name = get_task(task).name
    return [m for t, m in paper_cells() if t == name]


def plan(
    algos: list[str],
    tasks: list[str],
    mixes: list[str],
    seeds: list[int],
    preset: str,
    variant: str,
    out: Path,
    overrides: dict[str, Any] | None = None,
) -> list[SweepItem]:
    """The runs of a grid (validated: an unknown name fails before anything runs).

    ``mixes`` may be ``["paper"]``: each task's mixtures in the paper's Table I (14 cells over
    the four tasks; :func:`rbsl_lab.results.paper_cells`).
    """
    items = []
    for task in tasks:
        for mix in _mixes_for(task, mixes):
            for algo in algos:
                for seed in seeds:
                    cfg = resolve_config(algo, task, mix, seed, preset, variant, **(overrides or {}))
                    suffix = "_release" if variant == "release" else ""
                    items.append(SweepItem(cfg, out / f"{algo}_{cfg.task}_{mix}_s{seed}{suffix}"))
    return items


def run_one(item: SweepItem, data_dir: Path | None) -> dict[str, Any]:
    """Train (or resume) one run; returns its summary."""
    from rbsl_lab.train import resume, train

    if (item.run_dir / "config.json").exists():
        return resume(item.run_dir, data_dir)
    return train(item.cfg, item.run_dir, data_dir)


def run_sweep(
    items: list[SweepItem],
    workers: int,
    data_dir: Path | None = None,
    on_done: Callable[[SweepItem, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every unfinished item on ``workers`` processes; returns the summaries of those run."""
    todo = [it for it in items if not (it.run_dir / "summary.json").exists()]
    results: list[dict[str, Any]] = []
    if workers == 1:
        for it in todo:
            s = run_one(it, data_dir)
            results.append(s)
            if on_done:
                on_done(it, s)
        return results
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        pending: dict[Future[dict[str, Any]], SweepItem] = {pool.submit(run_one, it, data_dir): it for it in todo}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                it = pending.pop(fut)
                s = fut.result()
                results.append(s)
                if on_done:
                    on_done(it, s)
    return results
