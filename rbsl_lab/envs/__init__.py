"""The obstacle tasks, registered with Gymnasium under the ``rbsl_lab/`` namespace.

The four Fetch tasks of the paper's Table I (``TASKS``) and the Panda push task of its Table II
(``rbsl_lab/PandaPushObstacle-v0``, :mod:`rbsl_lab.envs.panda_obstacle`); ``ALL_TASKS`` holds all five.

Importing :mod:`rbsl_lab` registers them (lazily: MuJoCo loads on the first ``make``)::

    import gymnasium as gym
    import rbsl_lab  # noqa: F401

    env = gym.make("rbsl_lab/FetchPushObstacle-v0")           # horizon 50
    env = gym.make("rbsl_lab/FetchPushObstacle-v0", cost_box="release")

or, with a short name and a clear error for a wrong one, :func:`make`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from rbsl_lab.envs.cost import COST_VARIANTS, CostBox, compute_cost, inside_box
from rbsl_lab.envs.tasks import ALL_TASKS, HORIZON, PANDA_PUSH, TASKS, TaskSpec, UnknownTaskError, get_task

__all__ = [
    "ALL_TASKS",
    "COST_VARIANTS",
    "HORIZON",
    "PANDA_PUSH",
    "TASKS",
    "CostBox",
    "TaskSpec",
    "UnknownTaskError",
    "compute_cost",
    "get_task",
    "inside_box",
    "make",
    "register_envs",
]

_CLASS_NAMES = {
    "reach": "FetchReachObstacleEnv",
    "push": "FetchPushObstacleEnv",
    "pickandplace": "FetchPickAndPlaceObstacleEnv",
    "slide": "FetchSlideObstacleEnv",
}


def register_envs() -> None:
    """Register the five tasks with Gymnasium (idempotent; entry points load lazily)."""
    for name, spec in ALL_TASKS.items():
        if spec.env_id in gym.registry:
            continue
        gym.register(
            id=spec.env_id,
            entry_point=spec.entry_point or f"rbsl_lab.envs.fetch_obstacle:{_CLASS_NAMES[name]}",
            max_episode_steps=HORIZON,
        )


def make(task: str, **options: Any) -> gym.Env[Any, Any]:
    """``gymnasium.make`` for an obstacle task given by any of its names.

    Args:
        task: ``"reach"``, ``"push"``, ``"pickandplace"``/``"pick"``, ``"slide"``, ``"panda_push"``, or a title
            or Gymnasium id (see :func:`rbsl_lab.envs.tasks.get_task`).
        **options: Environment options (``cost_box``, ``render_mode``, ``width``, ``height``,
            ``default_camera_config``, plus Gymnasium's own ``max_episode_steps`` etc.).

    Returns:
        The environment, wrapped by Gymnasium's usual ``TimeLimit`` (50 steps) and checkers.

    Raises:
        UnknownTaskError: for an unknown task (the message lists the valid ones).
        InvalidOptionError: for an unknown option (the message lists the valid ones).
    """
    spec = get_task(task)
    register_envs()
    return gym.make(spec.env_id, **options)


register_envs()
