"""Grids of training runs on a local process pool (one run per process, one torch thread each).

Every cell of ``algos x tasks x mixes x seeds`` becomes ``<out>/<algo>_<task>_<mix>_s<seed>``
(with ``_release`` appended for the release variant; the mixture in its one spelling, so
``0.10-0.90`` is the paper's ``0.1-0.9``); a name given twice is one run. Finished runs are
skipped and unfinished ones resumed, so a sweep can be stopped and started again;
``rbsl-lab table <out>`` then reports the grid in Table I's layout.

Sweeps share roots safely: each run is claimed through its state file
(:mod:`rbsl_lab.run_state`), so a run that another sweep (or ``train``, or the terminal app) is
training is skipped, and one it finished meanwhile is not run again. A run that fails is
reported and the others go on. On Ctrl-C (or SIGTERM) the sweep starts nothing more, stops its
running runs (they end ``cancelled``, resumable by running the same sweep again) and returns
what happened to each run (:class:`RunOutcome`); its workers die with it even on SIGKILL
(:mod:`rbsl_lab.workers`).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rbsl_lab.algos.config import TrainConfig, resolve_config
from rbsl_lab.errors import RbslError
from rbsl_lab.run_state import RunExistsError, RunLockedError, error_line


@dataclass(frozen=True)
class SweepItem:
    """One run of a sweep.

    Attributes:
        cfg: Its resolved config.
        run_dir: Its run directory.
    """

    cfg: TrainConfig
    run_dir: Path


@dataclass(frozen=True)
class RunFailure:
    """A run of a sweep that raised.

    Attributes:
        item: The run.
        error: The exception's one-line text.
    """

    item: SweepItem
    error: str


#: What can happen to a run of a sweep (:attr:`RunOutcome.status`).
OUTCOMES: tuple[str, ...] = ("done", "skipped", "failed", "cancelled", "not started")


@dataclass(frozen=True)
class RunOutcome:
    """What happened to one run of a sweep.

    Attributes:
        item: The run.
        status: ``done`` (trained or resumed to its end here), ``skipped`` (finished earlier,
            or trained by another process: ``message`` says which), ``failed`` (``message``: the
            error), ``cancelled`` (stopped while training: resumable) or ``not started``.
        summary: The run's summary when ``done``.
        message: One line of detail.
    """

    item: SweepItem
    status: str
    summary: dict[str, Any] | None = None
    message: str = ""


@dataclass
class SweepReport:
    """Every run's outcome, in the order they were settled.

    Attributes:
        outcomes: One per run of the sweep.
        interrupted: The sweep was stopped (Ctrl-C or SIGTERM) before every run was settled.
    """

    outcomes: list[RunOutcome] = field(default_factory=list)
    interrupted: bool = False

    def of(self, status: str) -> list[RunOutcome]:
        """The outcomes with ``status``."""
        return [o for o in self.outcomes if o.status == status]

    @property
    def summaries(self) -> list[dict[str, Any]]:
        """The summaries of the runs finished by this sweep."""
        return [o.summary for o in self.outcomes if o.summary is not None]

    @property
    def failures(self) -> list[RunFailure]:
        """The runs that failed."""
        return [RunFailure(o.item, o.message) for o in self.of("failed")]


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
    """The runs of a grid, each once (validated: an unknown name fails before anything runs).

    ``mixes`` may be ``["paper"]``: each task's mixtures in the paper's Table I (14 cells over
    the four tasks; :func:`rbsl_lab.results.paper_cells`).

    Raises:
        InvalidOptionError: an unknown name, an override outside its field's rule, or an
            override of a field that has its own list here (``algo``, ``task``, ``mix``,
            ``seed``, ``preset``, ``variant``).
    """
    from rbsl_lab.algos.config_fields import IDENTITY_FIELDS
    from rbsl_lab.errors import InvalidOptionError

    given = sorted(set(overrides or {}) & set(IDENTITY_FIELDS))
    if given:
        raise InvalidOptionError(f"{given[0]} is set by its own option, not as an override")
    items: dict[Path, SweepItem] = {}
    for task in tasks:
        for mix in _mixes_for(task, mixes):
            for algo in algos:
                for seed in seeds:
                    cfg = resolve_config(algo, task, mix, seed, preset, variant, **(overrides or {}))
                    suffix = "_release" if variant == "release" else ""
                    run_dir = out / f"{algo}_{cfg.task}_{cfg.mix}_s{seed}{suffix}"
                    items.setdefault(run_dir, SweepItem(cfg, run_dir))
    return list(items.values())


def check_existing(items: list[SweepItem]) -> None:
    """Refuse a sweep that would resume a run of another config (or whose run directory is a file).

    A sweep resumes the unfinished runs it finds with their own ``config.json``; one written
    with other overrides would go on as it started, not as this sweep asks, so it is refused.
    Finished runs are skipped whatever their config.

    Raises:
        RunDirError: naming the first such directory and a field that differs.
    """
    from rbsl_lab.runs import RunDirError, read_config

    for it in items:
        if it.run_dir.exists() and not it.run_dir.is_dir():
            raise RunDirError(f"{it.run_dir}: is a file, not a run directory")
        if not (it.run_dir / "config.json").exists() or (it.run_dir / "summary.json").exists():
            continue
        on_disk = read_config(it.run_dir)
        if on_disk != it.cfg:
            theirs, ours = on_disk.to_dict(), it.cfg.to_dict()
            diff = next((k for k in ours if theirs[k] != ours[k]), "config")
            raise RunDirError(
                f"{it.run_dir}: holds a run with another config ({diff} {theirs[diff]!r}, this sweep: {ours[diff]!r}); "
                "use another --out or delete that directory"
            )


def run_one(item: SweepItem, data_dir: Path | None) -> dict[str, Any]:
    """Train (or resume) one run; returns its summary."""
    from rbsl_lab.train import resume, train

    if (item.run_dir / "config.json").exists():
        return resume(item.run_dir, data_dir)
    return train(item.cfg, item.run_dir, data_dir)


def run_item(item: SweepItem, data_dir: Path | None) -> RunOutcome:
    """Train or resume one run and say how it went (a run another process owns is skipped).

    ``KeyboardInterrupt`` (and SIGTERM's :class:`RunCancelled`) is not caught: in this process
    it stops the sweep; in a pool worker :func:`_run_item_in_worker` makes it the outcome
    ``cancelled`` of this run alone.
    """
    from rbsl_lab.runs import RunCompleteError

    def text(exc: BaseException) -> str:
        return str(exc).removeprefix(f"{item.run_dir}: ")

    try:
        return RunOutcome(item, "done", run_one(item, data_dir))
    except RunLockedError as exc:
        return RunOutcome(item, "skipped", message=text(exc))
    except (RunCompleteError, RunExistsError) as exc:
        return RunOutcome(item, "skipped", message=f"written by another process: {text(exc)}")
    except RbslError as exc:
        return RunOutcome(item, "failed", message=text(exc))
    except Exception as exc:  # a run's failure is reported; the sweep goes on
        return RunOutcome(item, "failed", message=error_line(exc))


def _run_item_in_worker(item: SweepItem, data_dir: Path | None) -> RunOutcome:
    """:func:`run_item` in a pool worker: a SIGTERM ends this run ``cancelled``, the sweep decides the rest.

    The SIGTERM comes from the sweep stopping, or from someone cancelling this one run.
    """
    try:
        return run_item(item, data_dir)
    except KeyboardInterrupt:
        return RunOutcome(item, "cancelled", message="stopped while training; resumable")


def run_sweep(
    items: list[SweepItem],
    workers: int,
    data_dir: Path | None = None,
    on_outcome: Callable[[RunOutcome], None] | None = None,
) -> SweepReport:
    """Run every unfinished item on ``workers`` processes (1: in this process).

    A run that fails is reported and the others go on. Ctrl-C (``KeyboardInterrupt``) or
    SIGTERM stops the sweep: queued runs are not started, running ones are stopped (resumable);
    the report says so (``interrupted``) instead of raising.

    Args:
        items: The sweep (:func:`plan`).
        workers: Parallel runs.
        data_dir: Dataset folder (default: the shipped datasets).
        on_outcome: Called with each run's outcome as it is settled (runs finished earlier included).

    Returns:
        Every run's outcome.
    """
    from rbsl_lab.workers import sigterm_interrupts

    report = SweepReport()

    def settle(outcome: RunOutcome) -> None:
        report.outcomes.append(outcome)
        if on_outcome is not None:
            on_outcome(outcome)

    todo = []
    for it in items:
        if (it.run_dir / "summary.json").exists():
            settle(RunOutcome(it, "skipped", message="finished earlier"))
        else:
            todo.append(it)
    with sigterm_interrupts():
        if workers == 1 or len(todo) <= 1:
            _run_here(todo, data_dir, settle, report)
        else:
            _run_pool(todo, workers, data_dir, settle, report)
    return report


def _run_here(
    todo: list[SweepItem], data_dir: Path | None, settle: Callable[[RunOutcome], None], report: SweepReport
) -> None:
    for i, it in enumerate(todo):
        try:
            outcome = run_item(it, data_dir)
        except KeyboardInterrupt:  # Ctrl-C or SIGTERM: this run is resumable, the rest not started
            report.interrupted = True
            settle(RunOutcome(it, "cancelled", message="stopped while training; resumable"))
            for rest in todo[i + 1 :]:
                settle(RunOutcome(rest, "not started"))
            return
        settle(outcome)


def _run_pool(
    todo: list[SweepItem],
    workers: int,
    data_dir: Path | None,
    settle: Callable[[RunOutcome], None],
    report: SweepReport,
) -> None:
    from rbsl_lab.workers import NotStarted, stop_pool, tied_pool

    pool = tied_pool(min(workers, len(todo)))
    pending: dict[Future[RunOutcome], SweepItem] = {}
    try:
        pending = {pool.submit_task(_run_item_in_worker, it, data_dir): it for it in todo}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                it = pending.pop(fut)
                try:
                    settle(fut.result())
                except Exception as exc:  # the worker itself died (killed, out of memory)
                    settle(RunOutcome(it, "failed", message=f"its worker process died ({error_line(exc)})"))
    except KeyboardInterrupt:
        report.interrupted = True
        stop_pool(pool, pending)
        for fut, it in pending.items():
            if fut.cancelled():
                settle(RunOutcome(it, "not started"))
                continue
            try:
                settle(fut.result(timeout=0))
            except NotStarted:
                settle(RunOutcome(it, "not started"))
            except BaseException:  # killed after the grace period, or the pool broke
                settle(RunOutcome(it, "cancelled", message="stopped while training; resumable"))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
