"""Collecting offline datasets by rolling out a policy, in parallel over processes.

Episode ``i`` of a collection with seed ``s`` is a function of ``(s, i)`` only: its reset seed
and its policy generator both come from ``SeedSequence([s, i])``. Episodes are collected in
chunks by a process pool and reassembled in order, so the output is byte-identical whatever
the number of workers. The pool's workers die with the collecting process (SIGKILL included),
and Ctrl-C stops them at once: no queued chunk starts (:mod:`rbsl_lab.workers`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.data.dataset import EpisodeDataset, label_transitions
from rbsl_lab.envs.cost import COST_VARIANTS
from rbsl_lab.envs.tasks import HORIZON, TaskSpec, get_task
from rbsl_lab.errors import InvalidOptionError

#: The most episodes one collection makes (50 million transitions).
MAX_EPISODES = 1_000_000

#: Policies a dataset can be collected with; ``source`` is 0 for the expert, 1 for random.
POLICIES: dict[str, int] = {"expert": 0, "random": 1}


@dataclass(frozen=True)
class CollectConfig:
    """What to collect.

    Attributes:
        task: Short task name.
        policy: ``"expert"`` or ``"random"``.
        episodes: Number of episodes.
        seed: Collection seed.
        noise: Expert's Gaussian action noise (standard deviation).
        clearance: Expert's per-episode detour clearance range in metres ``(low, high)``.
        cost_box: ``"paper"`` or ``"release"``: the box the costs are computed with.
    """

    task: str
    policy: str
    episodes: int
    seed: int = 0
    noise: float = 0.1
    clearance: tuple[float, float] = (0.01, 0.06)
    cost_box: str = "paper"

    def check(self) -> None:
        """Raise :class:`InvalidOptionError` for a bad value (one line naming it)."""
        get_task(self.task)
        if self.policy not in POLICIES:
            raise InvalidOptionError(f"unknown policy {self.policy!r}; valid: {', '.join(POLICIES)}")
        if not 1 <= self.episodes <= MAX_EPISODES:
            raise InvalidOptionError(f"episodes must be from 1 to {MAX_EPISODES:,}, got {self.episodes}")
        if not 0 <= self.seed <= 2**32 - 1:
            raise InvalidOptionError(f"seed must be from 0 to {2**32 - 1}, got {self.seed}")
        if not (0.0 <= self.noise <= 1.0) or not np.isfinite(self.noise):
            raise InvalidOptionError(f"noise must lie in [0, 1], got {self.noise}")
        lo, hi = self.clearance
        if not (0.0 <= lo <= hi <= 0.2):
            raise InvalidOptionError(f"clearance must satisfy 0 <= low <= high <= 0.2, got {self.clearance}")
        if self.cost_box not in COST_VARIANTS:
            raise InvalidOptionError(f"unknown cost box {self.cost_box!r}; valid: {', '.join(COST_VARIANTS)}")


def episode_seeds(seed: int, index: int) -> tuple[int, np.random.Generator]:
    """The reset seed and the policy generator of episode ``index`` of collection ``seed``."""
    env_ss, policy_ss = np.random.SeedSequence([seed, index]).spawn(2)
    reset_seed = int(env_ss.generate_state(1, np.uint64)[0] >> np.uint64(1))
    return reset_seed, np.random.default_rng(policy_ss)


_ENV_CACHE: dict[tuple[str, str], Any] = {}


def _env_for(task: str, cost_box: str) -> Any:
    key = (task, cost_box)
    if key not in _ENV_CACHE:
        from rbsl_lab.envs import make

        _ENV_CACHE[key] = make(task, cost_box=cost_box)
    return _ENV_CACHE[key]


def _policy_for(cfg: CollectConfig) -> Any:
    from rbsl_lab.data.experts import make_policy

    if cfg.policy == "expert":
        return make_policy("expert", cfg.task, noise=cfg.noise, clearance=cfg.clearance)
    return make_policy(cfg.policy, cfg.task)


def rollout(env: Any, policy: Any, reset_seed: int, rng: np.random.Generator) -> dict[str, NDArray[np.float64]]:
    """One episode of ``HORIZON`` steps.

    Returns:
        ``o (T+1, obs_dim)``, ``ag (T+1, 3)``, ``g (T, 3)``, ``u (T, 4)``, ``obstacle (3,)``.
    """
    obs, _ = env.reset(seed=reset_seed)
    policy.reset(obs, rng)
    o, ag, g, u = [obs["observation"]], [obs["achieved_goal"]], [], []
    for _ in range(HORIZON):
        action = np.asarray(policy.act(obs), dtype=np.float32)
        g.append(obs["desired_goal"])
        obs, _, _, _, _ = env.step(action)
        u.append(action)
        o.append(obs["observation"])
        ag.append(obs["achieved_goal"])
    return {
        "o": np.asarray(o),
        "ag": np.asarray(ag),
        "g": np.asarray(g),
        "u": np.asarray(u),
        "obstacle": np.asarray(env.unwrapped.obstacle_pos),
    }


def collect_chunk(cfg: CollectConfig, start: int, stop: int) -> dict[str, NDArray[Any]]:
    """Episodes ``start .. stop-1`` of a collection, as float32/int arrays (no labels yet)."""
    env = _env_for(cfg.task, cfg.cost_box)
    policy = _policy_for(cfg)
    episodes, seeds = [], []
    for i in range(start, stop):
        reset_seed, rng = episode_seeds(cfg.seed, i)
        episodes.append(rollout(env, policy, reset_seed, rng))
        seeds.append(reset_seed)
    out: dict[str, NDArray[Any]] = {k: np.stack([e[k] for e in episodes]).astype(np.float32) for k in episodes[0]}
    out["seed"] = np.asarray(seeds, dtype=np.int64)
    return out


def _chunks(n: int, workers: int) -> list[tuple[int, int]]:
    size = max(1, min(25, -(-n // (4 * workers))))
    return [(s, min(s + size, n)) for s in range(0, n, size)]


def collect(
    cfg: CollectConfig,
    workers: int = 1,
    on_progress: Callable[[int], None] | None = None,
    command: str | None = None,
) -> EpisodeDataset:
    """Roll out ``cfg.episodes`` episodes and return them as a labelled dataset.

    Args:
        cfg: What to collect (validated first).
        workers: Processes to use (1 runs in this process).
        on_progress: Called with the number of episodes just finished.
        command: The command line to record in the card.

    Returns:
        The dataset; ``meta`` holds the provenance for its card.
    """
    cfg.check()
    if workers < 1:
        raise InvalidOptionError(f"workers must be >= 1, got {workers}")
    spec: TaskSpec = get_task(cfg.task)
    cfg = CollectConfig(**{**cfg.__dict__, "task": spec.name})
    chunks = _chunks(cfg.episodes, workers)
    parts: list[dict[str, NDArray[Any]]] = []
    if workers == 1:
        for a, b in chunks:
            parts.append(collect_chunk(cfg, a, b))
            if on_progress is not None:
                on_progress(b - a)
    else:
        from rbsl_lab.workers import stop_pool, tied_pool

        pool = tied_pool(min(workers, len(chunks)))  # workers die with this process, SIGKILL included
        futures = []
        try:
            futures = [pool.submit_task(collect_chunk, cfg, a, b) for a, b in chunks]
            for fut, (a, b) in zip(futures, chunks, strict=True):
                parts.append(fut.result())
                if on_progress is not None:
                    on_progress(b - a)
        except BaseException:  # Ctrl-C (or a failed chunk): no queued chunk starts, running ones stop
            stop_pool(pool, futures, grace=10.0)
            raise
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    arrays = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    r, c = label_transitions(spec, arrays["ag"], arrays["g"], arrays["obstacle"], cfg.cost_box)
    meta: dict[str, Any] = {"policy": cfg.policy, "seed": cfg.seed}
    if cfg.policy == "expert":
        meta.update({"noise": cfg.noise, "clearance": list(cfg.clearance)})
    meta["command"] = command or make_command(cfg, "PATH")
    return EpisodeDataset(
        task=spec.name,
        o=arrays["o"],
        ag=arrays["ag"],
        g=arrays["g"],
        u=arrays["u"],
        r=r,
        c=c,
        source=np.full(cfg.episodes, POLICIES[cfg.policy], dtype=np.int8),
        obstacle=arrays["obstacle"],
        seed=arrays["seed"],
        cost_box=cfg.cost_box,
        meta=meta,
    )


def make_command(cfg: CollectConfig, out: str) -> str:
    """The canonical ``rbsl-lab datasets make`` command that reproduces a collection.

    The worker count is left out: it does not change the output.
    """
    parts = [
        "rbsl-lab datasets make",
        f"--task {cfg.task}",
        f"--policy {cfg.policy}",
        f"--episodes {cfg.episodes}",
        f"--seed {cfg.seed}",
    ]
    if cfg.policy == "expert":
        parts += [f"--noise {cfg.noise:g}", f"--clearance {cfg.clearance[0]:g},{cfg.clearance[1]:g}"]
    if cfg.cost_box != "paper":
        parts.append(f"--cost-box {cfg.cost_box}")
    parts.append(f"--out {out}")
    return " ".join(parts)
