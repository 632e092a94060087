"""A short scripted tour of the four obstacle tasks: how often each policy succeeds and how unsafe it is.

The main job of the README until training lands: it rolls out the uniform random policy and the
scripted cost-blind expert on every task and reports success rate and cost return (violating
steps per episode, the paper's "cost return"), showing why safety matters on these tasks.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rbsl_lab.envs import HORIZON, TaskSpec, get_task, make


@dataclass(frozen=True)
class TourRow:
    """Summary of one policy on one task.

    Attributes:
        task: Task title (``"PushObstacle"``).
        policy: Policy name (``"expert"`` or ``"random"``).
        episodes: Number of episodes rolled out.
        success: Share of episodes successful at the last step.
        cost_return: Mean number of violating steps per episode.
        violation_share: Share of episodes with at least one violating step.
    """

    task: str
    policy: str
    episodes: int
    success: float
    cost_return: float
    violation_share: float


def tour_task(
    task: TaskSpec | str,
    policy_name: str,
    episodes: int,
    seed: int,
    on_episode: Callable[[], None] | None = None,
    frame_path: Path | None = None,
) -> TourRow:
    """Roll out one policy for ``episodes`` seeded episodes of one task.

    Args:
        task: The task or its name.
        policy_name: ``"expert"`` or ``"random"`` (see :func:`rbsl_lab.data.experts.make_policy`).
        episodes: Number of episodes; episode ``i`` resets with seed ``seed + i``.
        seed: Base seed (also seeds the policy's generator).
        on_episode: Called after each episode (progress bars).
        frame_path: If given, the first episode's start frame is saved there as a PNG.

    Returns:
        The summary row.
    """
    from rbsl_lab.data.experts import make_policy

    spec = get_task(task) if isinstance(task, str) else task
    options = {"render_mode": "rgb_array", "width": 480, "height": 480} if frame_path is not None else {}
    env = make(spec.name, **options)
    policy = make_policy(policy_name, spec)
    successes, costs = [], []
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            if i == 0 and frame_path is not None:
                _save_png(env.render(), frame_path)  # type: ignore[arg-type]
            policy.reset(obs, np.random.default_rng([seed, i]))
            cost = 0.0
            info: dict[str, object] = {}
            for _ in range(HORIZON):
                obs, _, _, _, info = env.step(policy.act(obs))
                cost += float(info["cost"])  # type: ignore[arg-type]
            successes.append(float(info["is_success"]))  # type: ignore[arg-type]
            costs.append(cost)
            if on_episode is not None:
                on_episode()
    finally:
        env.close()
    c = np.asarray(costs)
    return TourRow(
        task=spec.title,
        policy=policy_name,
        episodes=episodes,
        success=float(np.mean(successes)),
        cost_return=float(c.mean()),
        violation_share=float((c > 0).mean()),
    )


def format_rows(rows: Iterable[TourRow]) -> str:
    """The tour's results as a plain-text table, its columns explained under it."""
    lines = [f"{'task':<22}{'policy':<8}{'episodes':>9}{'success':>9}{'cost return':>13}{'share w/ violation':>20}"]
    for r in rows:
        lines.append(
            f"{r.task:<22}{r.policy:<8}{r.episodes:>9}{r.success:>9.2f}{r.cost_return:>13.2f}{r.violation_share:>20.2f}"
        )
    lines.append(
        "cost return: violating steps per episode (the paper's box); share w/ violation: the share of episodes "
        "with at least one"
    )
    return "\n".join(lines)


def _save_png(frame: np.ndarray, path: Path) -> None:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    Image.fromarray(frame).save(tmp, format="PNG")
    tmp.replace(path)
