"""Evaluation: roll out an agent on fixed episodes and report what the paper's Table I reports.

Episode ``i`` of every evaluation resets with the same seed (from ``SeedSequence([EVAL_SEED, i])``),
so all algorithms and runs face the same scenes. Up to ``batch_envs`` environments step side by
side with one batched policy call per step.

Reported (metric names of :mod:`rbsl_lab.runs`): success rate (``is_success`` at the last step),
discounted return ``sum_t gamma^t r_t`` (0/1 rewards: the release's ``sum gamma^t (r + 1)``),
cost return (violating steps per episode, undiscounted as in Table I), the share of episodes
with a violation (both of these on the paper's box and on the release's, computed from the same
episodes' stored positions by :func:`box_costs`: one rollout, two numbers), the share of the
start-to-goal distance covered (:func:`goal_progress`), the share of steps where the recovery
policy acted, and mean Q_C.

Every episode is kept (``qpos`` per step, goal, obstacle, cost, reward, which policy acted,
Q_C), so pictures and tables never re-simulate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from rbsl_lab.algos.agent import Agent
from rbsl_lab.envs.cost import COST_VARIANTS, CostBox, compute_cost
from rbsl_lab.envs.tasks import HORIZON, SUCCESS_DISTANCE, TaskSpec, get_task

#: Base of the evaluation seeds, shared by every run.
EVAL_SEED = 20_231_101

_ENVS: dict[tuple[str, str], list[Any]] = {}


def eval_seed(index: int) -> int:
    """Reset seed of evaluation episode ``index``."""
    return int(np.random.SeedSequence([EVAL_SEED, index]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def _envs(task: str, cost_box: str, n: int) -> list[Any]:
    from rbsl_lab.envs import make

    pool = _ENVS.setdefault((task, cost_box), [])
    while len(pool) < n:
        pool.append(make(task, cost_box=cost_box).unwrapped)
    return pool[:n]


@dataclass(frozen=True)
class Evaluation:
    """One evaluation.

    Attributes:
        metrics: ``eval/...`` figures (see the module docstring).
        episodes: Per-episode arrays: ``qpos (E, T+1, nq)``, ``ag (E, T+1, 3)``, ``goal (E, 3)``,
            ``obstacle (E, 3)``, ``cost (E, T)`` (the environment's box), ``cost_paper (E, T)``
            and ``cost_release (E, T)`` (each box, from ``ag``, ``goal`` and ``obstacle``),
            ``reward (E, T)``, ``recovery (E, T)``, ``q_c (E, T)``, ``success (E,)``,
            ``seed (E,)``.
    """

    metrics: dict[str, float]
    episodes: dict[str, NDArray[Any]]


def evaluate(
    agent: Agent,
    task: str,
    episodes: int,
    gamma: float = 0.98,
    cost_box: str = "paper",
    use_recovery: bool = True,
    batch_envs: int = 25,
    on_episodes: Callable[[int], None] | None = None,
) -> Evaluation:
    """Roll out ``agent`` on evaluation episodes ``0 .. episodes-1``.

    Args:
        agent: The trained agent (switching on for RbSL unless ``use_recovery`` is false).
        task: Short task name.
        episodes: Number of episodes.
        gamma: Discount of the reported discounted return.
        cost_box: The environment's cost region (``eval/cost_return``, ``episodes["cost"]``);
            the figures of both boxes are reported whichever it is.
        use_recovery: RbSL only: allow switching to pi_r (false: pi_g alone, for ablations).
        batch_envs: Environments stepped together.
        on_episodes: Called with the number of episodes just finished (progress).

    Returns:
        The metrics and every episode.
    """
    spec = get_task(task)
    parts: list[dict[str, NDArray[Any]]] = []
    agent.eval()
    for start in range(0, episodes, batch_envs):
        idx = list(range(start, min(start + batch_envs, episodes)))
        envs = _envs(spec.name, cost_box, len(idx))
        parts.append(_rollout_group(agent, envs, idx, use_recovery))
        if on_episodes is not None:
            on_episodes(len(idx))
    agent.train()
    ep = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    for box, cost in box_costs(spec, ep["ag"], ep["goal"], ep["obstacle"]).items():
        ep[f"cost_{box}"] = cost
    discount = gamma ** np.arange(HORIZON)
    cost_return = ep["cost"].sum(1)
    per_box = {box: ep[f"cost_{box}"].sum(1) for box in COST_VARIANTS}
    metrics = {
        "eval/success": float(ep["success"].mean()),
        "eval/discounted_return": float((ep["reward"] * discount).sum(1).mean()),
        "eval/cost_return": float(cost_return.mean()),
        "eval/violation_share": float((cost_return > 0).mean()),
        **{f"eval/cost_return_{box}": float(c.mean()) for box, c in per_box.items()},
        **{f"eval/violation_share_{box}": float((c > 0).mean()) for box, c in per_box.items()},
        "eval/goal_progress": float(goal_progress(ep["ag"], ep["goal"]).mean()),
        "eval/recovery_frac": float(ep["recovery"].mean()),
        "eval/q_c_mean": float(ep["q_c"].mean()),
        "eval/episodes": float(episodes),
    }
    return Evaluation(metrics=metrics, episodes=ep)


def box_costs(
    spec: TaskSpec, ag: NDArray[Any], goal: NDArray[Any], obstacle: NDArray[Any]
) -> dict[str, NDArray[np.float32]]:
    """Each box's per-step cost of stored episodes, ``box -> (E, T)`` float32 (0 or 1).

    Step ``t``'s cost is that of the state it reached, ``ag[:, t + 1]``, as the environment's
    ``info["cost"]``; the obstacle stays where the reset put it (``obstacle``), so the stored
    positions are all either box needs.

    Args:
        spec: The task.
        ag: Achieved goals (the tested point) ``(E, T + 1, 3)``.
        goal: Desired goals ``(E, 3)`` (the release's box ignores points at the goal).
        obstacle: Obstacle centres ``(E, 3)``.
    """
    reached = ag[:, 1:].astype(np.float64)
    return {
        box: compute_cost(
            reached, obstacle.astype(np.float64)[:, None, :], goal.astype(np.float64)[:, None, :],
            CostBox.for_task(spec, box),
        )
        for box in COST_VARIANTS
    }  # fmt: skip


def goal_progress(ag: NDArray[Any], goal: NDArray[Any]) -> NDArray[np.float64]:
    """The share of the start-to-goal distance an episode covered, ``(N,)`` float64 in [-1, 1].

    ``(d_0 - d_T) / max(d_0, 0.05)`` with ``d_t = ||phi(s_t) - g||``: 1 ended on the goal, 0 ended
    as far away as it started, negative moved away (clipped at -1). Starts nearer than the success
    distance 0.05 are scaled by 0.05, not by ``d_0``, so an episode that starts on its goal and
    stays there scores 0. Success says only whether an episode ended within 0.05 of its goal;
    this says how far a policy that fails got, which is what a small training budget changes
    first.

    Args:
        ag: Achieved goals along the episodes ``(N, T + 1, 3)``.
        goal: Desired goals ``(N, 3)``.
    """
    d0 = np.linalg.norm(ag[:, 0].astype(np.float64) - goal, axis=-1)
    d_end = np.linalg.norm(ag[:, -1].astype(np.float64) - goal, axis=-1)
    out: NDArray[np.float64] = np.clip((d0 - d_end) / np.maximum(d0, SUCCESS_DISTANCE), -1.0, 1.0)
    return out


def _rollout_group(agent: Agent, envs: list[Any], idx: list[int], use_recovery: bool) -> dict[str, NDArray[Any]]:
    n = len(idx)
    seeds = np.array([eval_seed(i) for i in idx], dtype=np.int64)
    obs = [env.reset(seed=int(s))[0] for env, s in zip(envs, seeds, strict=True)]
    nq = envs[0].model.nq
    qpos = np.zeros((n, HORIZON + 1, nq), np.float32)
    ag = np.zeros((n, HORIZON + 1, 3), np.float32)
    cost = np.zeros((n, HORIZON), np.float32)
    reward = np.zeros((n, HORIZON), np.float32)
    recovery = np.zeros((n, HORIZON), bool)
    q_c = np.zeros((n, HORIZON), np.float32)
    success = np.zeros(n, np.float32)
    goal = np.stack([o["desired_goal"] for o in obs]).astype(np.float32)
    obstacle = np.stack([env.obstacle_pos for env in envs]).astype(np.float32)
    for j, env in enumerate(envs):
        qpos[j, 0] = env.data.qpos
        ag[j, 0] = obs[j]["achieved_goal"]
    for t in range(HORIZON):
        o = torch.from_numpy(np.stack([x["observation"] for x in obs]).astype(np.float32))
        g = torch.from_numpy(goal)
        d = agent.act(o, g, use_recovery=use_recovery)
        actions = d.action.numpy()
        recovery[:, t] = d.recovery.numpy()
        q_c[:, t] = d.q_c.numpy()
        for j, env in enumerate(envs):
            obs[j], r, _, _, info = env.step(actions[j])
            reward[j, t] = r
            cost[j, t] = info["cost"]
            qpos[j, t + 1] = env.data.qpos
            ag[j, t + 1] = obs[j]["achieved_goal"]
            if t == HORIZON - 1:
                success[j] = info["is_success"]
    return {
        "qpos": qpos,
        "ag": ag,
        "goal": goal,
        "obstacle": obstacle,
        "cost": cost,
        "reward": reward,
        "recovery": recovery,
        "q_c": q_c,
        "success": success,
        "seed": seeds,
    }


def format_metrics(label: str, metrics: dict[str, float]) -> str:
    """One labelled line of the headline figures."""
    return (
        f"{label:<40} success {metrics['eval/success']:.3f}  cost return {metrics['eval/cost_return']:.2f}  "
        f"discounted return {metrics['eval/discounted_return']:.2f}  "
        f"recovery steps {metrics['eval/recovery_frac']:.3f}  mean Q_C {metrics['eval/q_c_mean']:.3f}  "
        f"({int(metrics['eval/episodes'])} episodes)"
    )
