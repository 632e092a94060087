"""Training runs (paper Algorithm 1): data, networks, the update loop, evaluation, checkpoints.

``train(cfg, out)`` runs a fresh run into a new directory; ``resume(out)`` continues a run that
was killed, from its last checkpoint, and ends with the same ``metrics.jsonl`` as an
uninterrupted run (every random state is in the checkpoint; metric lines written after it are
dropped and rewritten).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from rbsl_lab.algos.agent import Agent
from rbsl_lab.algos.batch import TransitionSampler
from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.algos.nets import Normalizer
from rbsl_lab.data import DatasetError, EpisodeDataset, load, mix
from rbsl_lab.data.catalog import shipped_datasets_dir
from rbsl_lab.data.dataset import write_npz
from rbsl_lab.data.recovery import recovery_dataset, shape_costs
from rbsl_lab.envs.tasks import get_task
from rbsl_lab.errors import RbslError
from rbsl_lab.evaluate import Evaluation, evaluate
from rbsl_lab.heap import keep_freed_memory
from rbsl_lab.paths import atomic_write_bytes
from rbsl_lab.run_state import (
    CLAIM_LOCK,
    STATUS_FILE,
    RunExistsError,
    RunLockedError,
    ensure_free,
    own_run,
    read_state,
)
from rbsl_lab.runs import (
    RunCompleteError,
    RunDirError,
    atomic_write_json,
    load_checkpoint,
    read_config,
    read_metrics,
    save_checkpoint,
    truncate_metrics,
)
from rbsl_lab.tensorboard_log import MetricsLog


def default_data_dir(cfg: TrainConfig) -> Path:
    """The dataset folder a run reads when none is given.

    The ``small`` preset's larger datasets in the local cache
    (:func:`rbsl_lab.data.cache.cache_dir`); the shipped ``datasets/`` for every other preset.
    """
    if cfg.preset == "small":
        from rbsl_lab.data.cache import cache_dir

        return cache_dir("small")
    return shipped_datasets_dir()


def mixture_files(task: str, expert_share: float) -> list[str]:
    """The dataset files a mixture of ``task`` with ``expert_share`` in [0, 1] reads.

    ``<task>_expert.npz`` unless it has no expert share, ``<task>_random.npz`` unless it is all
    expert.
    """
    needed = (("expert", expert_share > 0), ("random", expert_share < 1))
    return [f"{task}_{kind}.npz" for kind, need in needed if need]


def load_training_data(cfg: TrainConfig, data_dir: Path | None = None) -> EpisodeDataset:
    """The mixture ``cfg.mix`` of ``<data_dir>/<task>_expert.npz`` and ``<task>_random.npz``.

    ``data_dir`` defaults to :func:`default_data_dir`. Each file's ``source`` labels must say
    what its name does (expert 0, random 1).
    """
    data_dir = data_dir or default_data_dir(cfg)
    if data_dir.exists() and not data_dir.is_dir():
        raise DatasetError(f"{data_dir}: not a directory (--data-dir names the folder of the datasets)")
    share = cfg.expert_share
    needed_files = mixture_files(cfg.task, share)
    loaded: dict[str, EpisodeDataset] = {}
    for kind in ("expert", "random"):
        path = data_dir / f"{cfg.task}_{kind}.npz"
        if path.name in needed_files:
            if not path.exists():
                how = "rbsl-lab datasets cache" if cfg.preset == "small" else "rbsl-lab datasets make"
                raise DatasetError(f"{path}: no such dataset (make it with '{how}')")
            loaded[kind] = load(path)
            want = 0 if kind == "expert" else 1
            if not bool((loaded[kind].source == want).all()):
                raise DatasetError(
                    f"{path}: its episodes are not all {kind} ones (source {want}); "
                    f"{cfg.task}_{kind}.npz must hold the {kind} data"
                )
    if share == 1.0:
        return loaded["expert"]
    if share == 0.0:
        return loaded["random"]
    names = (str(data_dir / f"{cfg.task}_expert.npz"), str(data_dir / f"{cfg.task}_random.npz"))
    return mix(loaded["expert"], loaded["random"], cfg.mix, names=names)


@dataclass
class _Run:
    cfg: TrainConfig
    agent: Agent
    goal_sampler: TransitionSampler
    recovery_sampler: TransitionSampler | None
    rng: np.random.Generator
    generator: torch.Generator


def build(cfg: TrainConfig, ds: EpisodeDataset) -> _Run:
    """Networks, samplers and random states of a fresh run (deterministic in ``cfg.seed``)."""
    keep_freed_memory()  # the allocator only: the same floats (rbsl_lab.heap)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    obs_norm = Normalizer.fit(torch.from_numpy(ds.o))
    goal_norm = Normalizer.fit(
        torch.cat([torch.from_numpy(ds.ag).reshape(-1, 3), torch.from_numpy(ds.g).reshape(-1, 3)])
    )
    generator = torch.Generator().manual_seed(cfg.seed)
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 7]))
    agent = Agent(cfg, obs_norm, goal_norm, generator, rng)
    goal_sampler = TransitionSampler(
        ds, None, cfg.relabel_prob, cfg.critic_original_share, cfg.unsafe_end_rule, cfg.offset_all_rows
    )
    recovery_sampler = None
    if cfg.algo == "rbsl":
        d_rec = recovery_dataset(ds, cfg.filtering, cfg.gamma)
        if d_rec.n_episodes == 0:
            raise DatasetError(
                f"the recovery dataset D_rec of {cfg.task} {cfg.mix} is empty ({cfg.filtering} filtering): "
                "no episode has both a reward and a cost"
            )
        recovery_sampler = TransitionSampler(
            d_rec, shape_costs(d_rec.c, cfg.shaping), cfg.relabel_prob, 0.0, cfg.unsafe_end_rule
        )
    return _Run(cfg, agent, goal_sampler, recovery_sampler, rng, generator)


def load_agent(run_dir: Path, which: str = "latest", limit: float | None = None) -> tuple[TrainConfig, Agent, int]:
    """The agent of a run directory from its ``latest`` or ``best`` checkpoint.

    Args:
        run_dir: The run directory.
        which: ``"latest"`` or ``"best"``.
        limit: Override of the constraint limit l (violations per episode) for RbSL's switching;
            converted to Q_C's scale for the run's Q_C form (``TrainConfig.with_cost_limit``).

    Returns:
        ``(config, agent, cycle of the checkpoint)``.
    """
    if which not in ("latest", "best"):
        raise RunDirError(f"unknown checkpoint {which!r}; valid: latest, best")
    cfg = read_config(run_dir)
    if limit is not None:
        if cfg.algo != "rbsl":
            raise RunDirError(f"{run_dir}: --limit sets RbSL's switching limit; this run is {cfg.algo}")
        cfg = cfg.with_cost_limit(limit)
    path = run_dir / "checkpoints" / f"{which}.pt"
    if not path.exists():
        raise RunDirError(f"{run_dir}: has no {which} checkpoint yet")
    state = load_checkpoint(path)
    spec = get_task(cfg.task)
    obs_norm = Normalizer(torch.zeros(spec.obs_dim), torch.ones(spec.obs_dim))
    goal_norm = Normalizer(torch.zeros(3), torch.ones(3))
    agent = Agent(cfg, obs_norm, goal_norm, torch.Generator())
    with _checkpoint_errors(path):
        agent.load_state_dict(state["agent"])
        cycle = state["cycle"]
        if not isinstance(cycle, int) or not 0 <= cycle <= cfg.cycles:
            raise ValueError(f"cycle {cycle!r} outside 0..{cfg.cycles}")
    return cfg, agent, cycle


@contextlib.contextmanager
def _checkpoint_errors(path: Path) -> Iterator[None]:
    """Turn a checkpoint that does not fit its run (parts missing, other sizes) into one line."""
    try:
        yield
    except KeyError as exc:
        raise RunDirError(f"{path}: lacks its part {exc} (a damaged or foreign checkpoint)") from None
    except (RuntimeError, ValueError, TypeError, IndexError, AttributeError) as exc:
        lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
        telling = ("size mismatch", "Missing key", "Unexpected key")
        first = next((ln for ln in lines if any(t in ln for t in telling)), lines[0] if lines else type(exc).__name__)
        first = first if len(first) <= 160 else first[:157] + "..."
        raise RunDirError(f"{path}: does not fit the run's config.json ({first})") from None


def _state(run: _Run, cycle: int, best: dict[str, Any] | None, window: list[dict[str, float]]) -> dict[str, Any]:
    state: dict[str, Any] = {
        "cycle": cycle,
        "window": [dict(m) for m in window],
        "agent": run.agent.state_dict(),
        "optimizers": {k: o.state_dict() for k, o in run.agent.optimizers().items()},
        "np_rng": run.rng.bit_generator.state,
        "torch_generator": run.generator.get_state(),
        "best": best,
    }
    state["extra"] = run.agent.goal.extra_state()
    return state


def _restore(run: _Run, state: dict[str, Any]) -> None:
    if not isinstance(state.get("cycle"), int) or not 0 <= state["cycle"] <= run.cfg.cycles:
        raise ValueError(f"cycle {state.get('cycle')!r} outside 0..{run.cfg.cycles}")
    run.agent.load_state_dict(state["agent"])
    for k, opt in run.agent.optimizers().items():
        opt.load_state_dict(state["optimizers"][k])
    run.rng.bit_generator.state = state["np_rng"]
    run.generator.set_state(state["torch_generator"])
    run.agent.goal.load_extra_state(state["extra"])


def _better(metrics: dict[str, float], best: dict[str, Any] | None) -> bool:
    """The release's criterion: higher success, then lower cost return."""
    if best is None:
        return True
    b = best["metrics"]
    s, bs = metrics["eval/success"], b["eval/success"]
    return bool(s > bs or (s == bs and metrics["eval/cost_return"] < b["eval/cost_return"]))


def save_episodes(path: Path, ev: Evaluation) -> None:
    """Write an evaluation's episodes as a deterministic ``.npz``, atomically."""
    tmp = path.with_name(f".{path.name}.tmp")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        write_npz(ev.episodes, tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)  # a failed write (a full disk) leaves no .eval_*.npz.tmp behind


def clear_dead_writes(run_dir: Path) -> list[Path]:
    """Remove the temporary files a killed writer left in ``checkpoints/`` and ``evals/``.

    Called under the run's claim (:func:`rbsl_lab.run_state.own_run`): no other process writes
    the run then, so every ``.<name>.tmp`` there (``.latest.pt.<pid>.tmp`` of a process killed
    inside ``torch.save``, ``.final.npz.tmp``) is a dead write.

    Returns:
        The files removed.
    """
    removed = []
    for folder in (run_dir / "checkpoints", run_dir / "evals"):
        if not folder.is_dir():
            continue
        for tmp in folder.glob(".*.tmp"):
            if tmp.is_file() or tmp.is_symlink():
                tmp.unlink(missing_ok=True)
                removed.append(tmp)
    return removed


ProgressFn = Callable[[int, dict[str, float]], None]


def _loop(
    run: _Run,
    run_dir: Path,
    start_cycle: int,
    best: dict[str, Any] | None,
    window: list[dict[str, float]],
    on_cycle: ProgressFn | None,
    stop_after: int | None,
    append_metrics: Callable[[dict[str, Any]], None],
) -> dict[str, Any]:
    cfg = run.cfg
    per_cycle = cfg.updates_per_cycle
    t0 = time.perf_counter()

    def goal_batch() -> Any:
        return run.goal_sampler.sample(run.rng, cfg.batch_size)

    def recovery_batch() -> Any:
        assert run.recovery_sampler is not None
        return run.recovery_sampler.sample(run.rng, cfg.recovery_batch_size)

    for cycle in range(start_cycle + 1, cfg.cycles + 1):
        metrics = run.agent.train_cycle(goal_batch, recovery_batch if run.recovery_sampler else None)
        bad = sorted(k for k, v in metrics.items() if not math.isfinite(v))
        if bad:
            raise TrainingDivergedError(
                f"{run_dir}: cycle {cycle}: {', '.join(bad)} became {metrics[bad[0]]} (training diverged); "
                "lower the learning rates or the loss weights"
            )
        window.append(metrics)
        if cycle % cfg.log_every == 0 or cycle == cfg.cycles:
            avg = {k: float(np.mean([m[k] for m in window])) for k in window[0]}
            append_metrics({"kind": "train", "cycle": cycle, "updates": cycle * per_cycle, **avg})
            window = []
        if cycle % cfg.eval_every == 0 and cycle != cfg.cycles:
            ev = evaluate(run.agent, cfg.task, cfg.eval_episodes, cfg.gamma)
            append_metrics({"kind": "eval", "cycle": cycle, "updates": cycle * per_cycle, **ev.metrics})
            save_episodes(run_dir / "evals" / f"cycle_{cycle:06d}.npz", ev)
            if _better(ev.metrics, best):
                best = {"cycle": cycle, "metrics": ev.metrics}
                save_checkpoint(run_dir / "checkpoints" / "best.pt", {"cycle": cycle, "agent": run.agent.state_dict()})
            save_checkpoint(run_dir / "checkpoints" / "latest.pt", _state(run, cycle, best, window))
        if on_cycle is not None:
            on_cycle(cycle, metrics)
        if stop_after is not None and cycle >= stop_after:
            raise KeyboardInterrupt(f"stopped after cycle {cycle}")

    final = evaluate(run.agent, cfg.task, cfg.final_episodes, cfg.gamma)
    append_metrics({"kind": "final", "cycle": cfg.cycles, "updates": cfg.cycles * per_cycle, **final.metrics})
    save_episodes(run_dir / "evals" / "final.npz", final)
    save_checkpoint(run_dir / "checkpoints" / "latest.pt", _state(run, cfg.cycles, best, []))
    if best is None:  # no periodic evaluation ran
        best = {"cycle": cfg.cycles, "metrics": final.metrics}
    summary = {
        "algo": cfg.algo,
        "task": cfg.task,
        "mix": cfg.mix,
        "seed": cfg.seed,
        "preset": cfg.preset,
        "variant": cfg.variant,
        "updates": cfg.cycles * per_cycle,
        "final": final.metrics,
        "best": best,
        "best_note": "best periodic evaluation (highest success, then lowest cost): optimistic, as the release reports",
        "wall_seconds_last_session": round(time.perf_counter() - t0, 2),
    }
    atomic_write_json(run_dir / "summary.json", summary)
    return summary


def _data_record(cfg: TrainConfig, data_dir: Path | None, ds: EpisodeDataset) -> dict[str, Any]:
    from rbsl_lab.data.dataset import content_sha256

    return {
        "data_dir": str((data_dir or default_data_dir(cfg)).resolve()),
        "episodes": ds.n_episodes,
        "expert_episodes": int((ds.source == 0).sum()),
        "random_episodes": int((ds.source == 1).sum()),
        "sha256": content_sha256(ds.arrays()),
    }


class TrainingDivergedError(RbslError, FloatingPointError):
    """A loss or statistic became NaN or infinite: the run stops (``failed``) instead of going on."""


def check_new_run_dir(run_dir: Path) -> None:
    """Refuse a path that cannot become a new run directory, before any work.

    It must be absent or empty (a state file alone, of an owner that died before writing
    anything, counts as empty), or hold a run that failed before its first checkpoint (nothing
    in it is worth keeping: the new run replaces it). No file may be at it or above it, and its
    nearest existing folder must be writable.

    Raises:
        RunDirError: naming the path and the problem.
        RunLockedError: a live process owns the directory.
    """
    if run_dir.is_symlink() and not run_dir.exists():
        raise RunDirError(f"{run_dir}: a broken symbolic link")
    if run_dir.exists():
        if not run_dir.is_dir():
            raise RunDirError(f"{run_dir}: is a file, not a directory (--out names a new run directory)")
        ensure_free(run_dir)
        try:
            entries = _run_entries(run_dir)
        except OSError as exc:
            raise RunDirError(f"{run_dir}: cannot be read ({exc.strerror})") from None
        if entries and not _replaceable(run_dir, read_state(run_dir).record or None):
            raise RunDirError(f"{run_dir}: already exists and is not empty (use --resume to continue a run)")
        existing = run_dir
    else:
        existing = run_dir.parent
        while not existing.exists() and not existing.is_symlink() and existing != existing.parent:
            existing = existing.parent
        if not existing.is_dir():
            raise RunDirError(f"{existing}: is a file, so {run_dir} cannot be created below it")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise RunDirError(f"{existing}: not writable, so {run_dir} cannot be written")


def _run_entries(run_dir: Path) -> list[Path]:
    """What a run directory holds besides its state file and the claimants' mutex."""
    return [p for p in run_dir.iterdir() if p.name not in (STATUS_FILE, CLAIM_LOCK)]


def _replaceable(run_dir: Path, record: dict[str, Any] | None) -> bool:
    """Whether a run directory holds a run that failed before its first checkpoint and summary."""
    return (
        record is not None
        and record.get("state") == "failed"
        and not (run_dir / "checkpoints" / "latest.pt").exists()
        and not (run_dir / "summary.json").exists()
    )


def _clear(run_dir: Path) -> None:
    """Remove a replaceable failed run's files (its state file is ours by now)."""
    for entry in _run_entries(run_dir):
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink(missing_ok=True)


def train(
    cfg: TrainConfig,
    run_dir: Path,
    data_dir: Path | None = None,
    on_cycle: ProgressFn | None = None,
    stop_after: int | None = None,
) -> dict[str, Any]:
    """Run ``cfg`` into the new directory ``run_dir``; returns the summary.

    The directory's state file is claimed for a fresh run (:func:`rbsl_lab.run_state.own_run`):
    a second writer started at the same time gets :class:`~rbsl_lab.run_state.RunLockedError`
    (or :class:`~rbsl_lab.run_state.RunExistsError` once the first has finished). A run that
    failed before its first checkpoint does not block a rerun into the same directory.

    Args:
        cfg: The resolved config.
        run_dir: Must not exist, or be empty, or hold a run that failed before its first checkpoint.
        data_dir: Where ``<task>_expert.npz`` / ``<task>_random.npz`` are (default: shipped).
        on_cycle: Called after every cycle with its index and metrics (progress bars).
        stop_after: Stop (raising ``KeyboardInterrupt``) after this cycle, as a kill would.
    """
    check_new_run_dir(run_dir)
    ds = load_training_data(cfg, data_dir)
    run = build(cfg, ds)
    MetricsLog.check_available(cfg.tensorboard)  # fails before anything is written without tensorboard
    data_record = _data_record(cfg, data_dir, ds)
    run_dir.mkdir(parents=True, exist_ok=True)

    def still_free(replaced: dict[str, Any] | None) -> None:  # under the claim: re-check what others may have done
        if _run_entries(run_dir) and not _replaceable(run_dir, replaced):
            raise RunExistsError(f"{run_dir}: another process wrote a run here meanwhile; choose another --out")

    with own_run(run_dir, cfg.cycles, "train", precheck=still_free) as owner:
        _clear(run_dir)  # a run that failed before its first checkpoint, replaced
        atomic_write_json(run_dir / "config.json", cfg.to_dict())
        atomic_write_json(run_dir / "data.json", data_record)
        atomic_write_bytes(run_dir / "metrics.jsonl", b"")
        log = MetricsLog(run_dir, cfg.tensorboard)
        try:
            return _loop(run, run_dir, 0, None, [], owner.wrap(on_cycle), stop_after, log)
        finally:
            log.close()


def _read_data_record(run_dir: Path) -> dict[str, Any]:
    """``data.json`` of a run (empty for runs that predate it)."""
    path = run_dir / "data.json"
    if not path.exists():
        return {}
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{path}: not readable JSON ({type(exc).__name__})") from None
    if not isinstance(record, dict) or not all(isinstance(record.get(k), str) for k in ("data_dir", "sha256")):
        raise RunDirError(f"{path}: not a data record (needs the strings data_dir and sha256)")
    return record


def _signature(path: Path) -> tuple[int, int, int] | None:
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def resume(
    run_dir: Path,
    data_dir: Path | None = None,
    on_cycle: ProgressFn | None = None,
    stop_after: int | None = None,
) -> dict[str, Any]:
    """Continue the run in ``run_dir`` from its last checkpoint (or from the start if it has none).

    The data come from the folder the run was started with (``data.json``) unless ``data_dir``
    is given; they must be the same data (checksum), or the run could not end as it would have.
    Everything is checked before the run is claimed; once it is, the checks another writer may
    have made stale (finished meanwhile, a newer checkpoint) are repeated under the claim.

    Raises:
        RunDirError: not a run, already complete, damaged files, other data.
        RunLockedError: a live process owns the run.
    """
    cfg = read_config(run_dir)
    summary_path = run_dir / "summary.json"
    if summary_path.exists():
        raise RunCompleteError(f"{run_dir}: the run is already complete ({cfg.cycles} cycles)")
    ensure_free(run_dir)  # a live owner: one clear error before any loading
    record = _read_data_record(run_dir)
    if data_dir is None and "data_dir" in record:
        data_dir = Path(record["data_dir"])
    ds = load_training_data(cfg, data_dir)
    if record and _data_record(cfg, data_dir, ds)["sha256"] != record["sha256"]:
        raise RunDirError(f"{run_dir}: the training data changed since the run started (checksum differs)")
    run = build(cfg, ds)
    ckpt = run_dir / "checkpoints" / "latest.pt"
    start, best, window = 0, None, []
    seen = _signature(ckpt)
    if seen is not None:
        state = load_checkpoint(ckpt)
        with _checkpoint_errors(ckpt):
            _restore(run, state)
            start, best, window = int(state["cycle"]), state["best"], list(state["window"])
    read_metrics(run_dir)  # a damaged metrics.jsonl: one clear error before the claim
    MetricsLog.check_available(cfg.tensorboard)

    def unchanged(
        replaced: dict[str, Any] | None,
    ) -> None:  # under the claim: another writer may have moved the run on meanwhile
        if summary_path.exists():
            raise RunCompleteError(f"{run_dir}: the run is already complete ({cfg.cycles} cycles), finished meanwhile")
        if _signature(ckpt) != seen:
            raise RunLockedError(f"{run_dir}: another process advanced this run meanwhile; resume it again")

    with own_run(run_dir, cfg.cycles, "resume", start, precheck=unchanged) as owner:
        clear_dead_writes(run_dir)
        truncate_metrics(run_dir, start)
        log = MetricsLog(run_dir, cfg.tensorboard)  # a TensorBoard log is rebuilt from the kept lines
        try:
            return _loop(run, run_dir, start, best, window, owner.wrap(on_cycle), stop_after, log)
        finally:
            log.close()
