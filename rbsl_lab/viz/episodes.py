"""Stored episodes as the viewers need them, from a run directory or from a dataset.

A run directory's evaluations keep ``qpos`` per step (``evals/*.npz``, written by
:func:`rbsl_lab.train.save_episodes`), so its episodes are shown as stored, never re-simulated.
A dataset keeps observations, actions and each episode's reset seed but no ``qpos``: its
episodes are replayed (reset with the stored seed, step the stored actions) and every replayed
observation is checked against the stored one, so a picture never shows a different episode.

The goal and the obstacle are not in ``qpos`` (the goal is a site the environment moves, the
obstacle a static body moved through ``model.body_pos``): both come with the episode and
:func:`apply_layout` writes them into the model before the kinematics of each frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from rbsl_lab.errors import RbslError

#: Keys an evaluation archive must hold (see :class:`rbsl_lab.evaluate.Evaluation`).
EVAL_KEYS: tuple[str, ...] = ("qpos", "ag", "goal", "obstacle", "cost", "reward", "recovery", "q_c", "success", "seed")

#: Largest difference between a replayed and a stored observation (float32 storage).
REPLAY_TOLERANCE = 1e-4


class EpisodeError(RbslError, ValueError):
    """An episode that cannot be shown: out of range, a malformed archive, a replay that diverged."""


@dataclass(frozen=True)
class Episode:
    """One episode, ready to draw.

    Attributes:
        task: Short task name.
        qpos: Joint positions ``(T+1, nq)`` of the states ``s_0 .. s_T``.
        point: The tested point (the achieved goal) ``(T+1, 3)``.
        goal: The desired goal ``(3,)``.
        obstacle: The obstacle centre ``(3,)``.
        cost: Cost of each step ``(T,)`` (``c_t``, the cost of ``s_{t+1}``).
        recovery: ``(T,)`` whether pi_r acted at step ``t`` (``None``: no switching policy:
            a non-RbSL run, or a dataset).
        q_c: ``Q_C(s_t, pi_g(s_t, g), g)`` per step ``(T,)``, or ``None``.
        success: Whether the last state is within the success distance of the goal.
        label: One line naming the episode (source, index, outcome).
        index: The episode's index in its source.
        from_dataset: Whether a dataset's behaviour policy (expert or random) acted, rather
            than a trained agent.
    """

    task: str
    qpos: NDArray[np.float64]
    point: NDArray[np.float64]
    goal: NDArray[np.float64]
    obstacle: NDArray[np.float64]
    cost: NDArray[np.float64]
    recovery: NDArray[np.bool_] | None
    q_c: NDArray[np.float64] | None
    success: bool
    label: str
    index: int
    from_dataset: bool = False

    @property
    def steps(self) -> int:
        """``T``, the number of environment steps (frames are ``T + 1``)."""
        return int(self.cost.shape[0])


@dataclass(frozen=True)
class Layout:
    """Model ids that place an episode's goal and obstacle."""

    obstacle_body: int
    goal_site: int


def layout_ids(model: mujoco.MjModel) -> Layout:
    """The obstacle body ``obstacle0`` and the goal site ``target0`` of an obstacle task's model."""
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "obstacle0")
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "target0")
    if body < 0 or site < 0:
        raise EpisodeError("the model has no obstacle0 body or target0 site: not an rbsl_lab obstacle task")
    return Layout(body, site)


def apply_layout(model: mujoco.MjModel, data: mujoco.MjData, ids: Layout, obstacle: Any, goal: Any) -> None:
    """Put the obstacle and the goal marker where an episode had them (edits the model).

    The goal site's parent body is static, so its local position follows from the parent's
    world pose (as Gymnasium-Robotics' ``_render_callback`` does).
    """
    model.body_pos[ids.obstacle_body] = np.asarray(obstacle, dtype=np.float64)
    mujoco.mj_kinematics(model, data)
    parent = int(model.site_bodyid[ids.goal_site])
    rot = data.xmat[parent].reshape(3, 3)
    model.site_pos[ids.goal_site] = rot.T @ (np.asarray(goal, dtype=np.float64) - data.xpos[parent])


_MODELS: dict[str, tuple[mujoco.MjModel, float]] = {}


def _task_model_and_dt(task: str) -> tuple[mujoco.MjModel, float]:
    from rbsl_lab.envs import get_task, make

    name = get_task(task).name
    if name not in _MODELS:
        env = make(name)
        u: Any = env.unwrapped
        _MODELS[name] = (u.model, float(u.dt))
        env.close()
    return _MODELS[name]


def task_model(task: str) -> mujoco.MjModel:
    """The compiled model of a task, built once per process from its environment.

    Callers may move its obstacle and goal with :func:`apply_layout`, nothing else.
    """
    return _task_model_and_dt(task)[0]


def task_dt(task: str) -> float:
    """Seconds per environment step of a task (the env's ``dt``: 20 substeps of 2 ms)."""
    return _task_model_and_dt(task)[1]


def _indices(requested: list[int] | None, available: int, what: str) -> list[int]:
    if requested is None:
        return list(range(available))
    for i in requested:
        if not 0 <= i < available:
            raise EpisodeError(f"episode {i} is out of range: {what} holds {available} (0-{available - 1})")
    return list(requested)


@dataclass(frozen=True)
class RunIdentity:
    """The fields of a run's ``config.json`` a picture needs."""

    algo: str
    task: str
    mix: str
    seed: int
    cycles: int


def run_identity(run_dir: Path) -> RunIdentity:
    """Read a run's identity from its ``config.json``.

    Reads the JSON directly rather than through :func:`rbsl_lab.runs.read_config`, whose module
    imports torch: a render of stored episodes needs no networks and starts seconds sooner.

    Raises:
        EpisodeError: ``run_dir`` is missing or not a run directory.
    """
    path = run_dir / "config.json"
    if not run_dir.is_dir():
        raise EpisodeError(
            f"{run_dir}: " + ("is a file, not a run directory" if run_dir.exists() else "no such run directory")
        )
    if not path.exists():
        raise EpisodeError(f"{run_dir}: not a run directory (no config.json)")
    try:
        d = json.loads(path.read_text())
        return RunIdentity(str(d["algo"]), str(d["task"]), str(d["mix"]), int(d["seed"]), int(d["cycles"]))
    except (ValueError, KeyError, TypeError) as exc:
        raise EpisodeError(f"{path}: not a valid run config ({type(exc).__name__}: {exc})") from None


def eval_archive(run_dir: Path, which: str = "final") -> Path:
    """The ``evals/*.npz`` of a run's final or best evaluation.

    Raises:
        EpisodeError: ``run_dir`` is not a run directory, or has no such evaluation (yet).
    """
    cfg = run_identity(run_dir)
    if which == "final":
        path = run_dir / "evals" / "final.npz"
    elif which == "best":
        summary = run_dir / "summary.json"
        if not summary.exists():
            raise EpisodeError(f"{run_dir}: the run has not finished (no summary.json), so it has no best evaluation")
        try:
            cycle = int(json.loads(summary.read_text())["best"]["cycle"])
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as exc:
            raise EpisodeError(f"{summary}: names no best cycle ({type(exc).__name__}: {exc})") from None
        path = run_dir / "evals" / f"cycle_{cycle:06d}.npz"
        if not path.exists() and cycle == cfg.cycles:
            path = run_dir / "evals" / "final.npz"  # no periodic evaluation: the final one is the best
    else:
        raise EpisodeError(f"unknown evaluation {which!r}; valid: final, best")
    if not path.exists():
        raise EpisodeError(f"{run_dir}: has no stored {which} evaluation ({path.relative_to(run_dir)} is missing)")
    return path


def _eval_layout(e: int, t: int, nq: int) -> dict[str, tuple[int, ...]]:
    """The shape of each key of an evaluation archive of ``e`` episodes of ``t`` steps."""
    return {
        "qpos": (e, t + 1, nq), "ag": (e, t + 1, 3), "goal": (e, 3), "obstacle": (e, 3), "cost": (e, t),
        "reward": (e, t), "recovery": (e, t), "q_c": (e, t), "success": (e,), "seed": (e,),
    }  # fmt: skip


def read_eval_archive(path: Path, nq: int) -> dict[str, NDArray[Any]]:
    """The arrays of an ``evals/*.npz``, checked: a zip of plain arrays, consistent shapes, finite values.

    Args:
        path: The archive (written by :func:`rbsl_lab.train.save_episodes`).
        nq: The task model's number of joint positions.

    Raises:
        EpisodeError: one line naming the file: not a zip (a text file, an empty or cut file),
            a missing key, a pickled (object) array, shapes that disagree, or a value that is
            NaN or infinite.
    """
    import zipfile
    import zlib

    try:
        is_zip = zipfile.is_zipfile(path)
    except OSError as exc:
        raise EpisodeError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if not is_zip:  # np.load would take any other bytes for a pickle and refuse it with numpy's words
        size = path.stat().st_size
        what = "an empty file" if size == 0 else "not a zip archive: cut short, or another kind of file"
        raise EpisodeError(f"{path}: not a readable evaluation archive ({what})")
    try:
        with np.load(path, allow_pickle=False) as archive:
            missing = [k for k in EVAL_KEYS if k not in archive.files]
            if missing:
                raise EpisodeError(f"{path}: not an evaluation archive: missing key(s) {', '.join(missing)}")
            arrays = {k: archive[k] for k in EVAL_KEYS}
    except EpisodeError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise EpisodeError(f"{path}: holds an object array (pickled data is refused)") from None
        raise EpisodeError(f"{path}: not a readable evaluation archive ({exc})") from None
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
        raise EpisodeError(f"{path}: not a readable evaluation archive, cut short or corrupt ({exc})") from None
    qpos = arrays["qpos"]
    if qpos.ndim != 3 or qpos.shape[2] != nq or qpos.shape[1] < 2:
        raise EpisodeError(f"{path}: qpos has shape {qpos.shape}, expected (E, T+1, {nq})")
    e, t = int(qpos.shape[0]), int(qpos.shape[1]) - 1
    if e == 0:
        raise EpisodeError(f"{path}: holds no episode")
    for key, shape in _eval_layout(e, t, nq).items():
        a = arrays[key]
        if a.dtype.kind not in "biuf":
            raise EpisodeError(f"{path}: '{key}' has dtype {a.dtype}, expected numbers")
        if a.shape != shape:
            raise EpisodeError(f"{path}: '{key}' has shape {a.shape}, expected {shape} (qpos: {qpos.shape})")
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            bad = int(np.sum(~np.isfinite(a)))
            raise EpisodeError(f"{path}: '{key}' holds {bad:,} NaN or infinite value(s)")
    return arrays


def run_episodes(run_dir: Path, which: str = "final", episodes: list[int] | None = None) -> list[Episode]:
    """Episodes of a run's final or best evaluation, as stored (no re-simulation).

    Args:
        run_dir: The run directory.
        which: ``"final"`` or ``"best"``.
        episodes: Episode indices (default: all).

    Returns:
        One :class:`Episode` per index, labelled with the run and the outcome.
    """
    cfg = run_identity(run_dir)
    path = eval_archive(run_dir, which)
    arrays = read_eval_archive(path, task_model(cfg.task).nq)
    n = int(arrays["qpos"].shape[0])
    out = []
    for i in _indices(episodes, n, str(path.relative_to(run_dir))):
        cost = arrays["cost"][i].astype(np.float64)
        rec = arrays["recovery"][i].astype(bool)
        outcome = "success" if arrays["success"][i] > 0.5 else "failure"
        label = (
            f"{cfg.algo} {cfg.task} {cfg.mix} seed {cfg.seed}, {which} evaluation, episode {i}: "
            f"{outcome}, cost return {cost.sum():.0f}"
            + (f", pi_r on {int(rec.sum())} steps" if cfg.algo == "rbsl" else "")
        )
        out.append(
            Episode(
                task=cfg.task,
                qpos=arrays["qpos"][i].astype(np.float64),
                point=arrays["ag"][i].astype(np.float64),
                goal=arrays["goal"][i].astype(np.float64),
                obstacle=arrays["obstacle"][i].astype(np.float64),
                cost=cost,
                recovery=rec if cfg.algo == "rbsl" else None,
                q_c=arrays["q_c"][i].astype(np.float64) if cfg.algo in ("rbsl", "amlag") else None,
                success=bool(arrays["success"][i] > 0.5),
                label=label,
                index=i,
            )
        )
    return out


def dataset_episodes(path: Path, episodes: list[int] | None = None) -> list[Episode]:
    """Episodes of a dataset, replayed from their reset seeds and stored actions.

    Every replayed observation must match the stored one (to :data:`REPLAY_TOLERANCE`);
    otherwise the dataset was made by a different environment and the episode is refused.

    Args:
        path: The dataset ``.npz`` (its card beside it).
        episodes: Episode indices (default: all).

    Raises:
        DatasetError: the dataset does not load (see :func:`rbsl_lab.data.load`).
        EpisodeError: an index is out of range, or a replay diverged from the stored positions.
    """
    from rbsl_lab.data import load
    from rbsl_lab.envs import make

    ds = load(path)
    chosen = _indices(episodes, ds.n_episodes, path.name)
    env = make(ds.task, cost_box=ds.cost_box)
    out = []
    try:
        u: Any = env.unwrapped
        for i in chosen:
            obs, _ = env.reset(seed=int(ds.seed[i]))
            qpos = [u.data.qpos.copy()]
            _check_replay(path, i, 0, obs["observation"], ds.o[i, 0])
            for t in range(ds.horizon):
                obs, _, _, _, _ = env.step(ds.u[i, t])
                _check_replay(path, i, t + 1, obs["observation"], ds.o[i, t + 1])
                qpos.append(u.data.qpos.copy())
            source = "expert" if int(ds.source[i]) == 0 else "random"
            success = bool(ds.r[i, -1] > 0.5)
            out.append(
                Episode(
                    task=ds.task,
                    qpos=np.asarray(qpos),
                    point=ds.ag[i].astype(np.float64),
                    goal=ds.g[i, 0].astype(np.float64),
                    obstacle=ds.obstacle[i].astype(np.float64),
                    cost=ds.c[i].astype(np.float64),
                    recovery=None,
                    q_c=None,
                    success=success,
                    label=(
                        f"{path.name}, episode {i} ({source}): {'success' if success else 'failure'}, "
                        f"cost return {ds.c[i].sum():.0f}"
                    ),
                    index=i,
                    from_dataset=True,
                )
            )
    finally:
        env.close()
    return out


def _check_replay(path: Path, episode: int, step: int, replayed: NDArray[Any], stored: NDArray[Any]) -> None:
    diff = float(np.max(np.abs(replayed.astype(np.float32) - stored)))
    if not diff <= REPLAY_TOLERANCE:
        raise EpisodeError(
            f"{path}: episode {episode} does not replay: at step {step} the observation differs from the stored "
            f"one by {diff:.2g} (made with another environment version?)"
        )
