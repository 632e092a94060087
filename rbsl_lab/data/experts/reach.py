"""The Reach expert: fly the grip site to the goal, around or over the floating box."""

from __future__ import annotations

from typing import Any

import numpy as np

from rbsl_lab.data.experts.planning import HAND, Vec, _Controller, _plan_column, _WaypointFollower
from rbsl_lab.envs.tasks import TaskSpec


class _ReachController(_Controller):
    """Reach: fly the grip site to the goal, around or over the floating box's column."""

    def __init__(self, task: TaskSpec, clearance: float, obs: dict[str, Any]) -> None:
        super().__init__(task, clearance, obs)
        grip = np.asarray(obs["observation"][0:3], dtype=np.float64)
        plan = _plan_column(grip, self.goal, self.obstacle, self.obstacle_half, HAND, clearance)
        self.follower = _WaypointFollower(plan)

    def act(self, obs: dict[str, Any]) -> Vec:
        grip = np.asarray(obs["observation"][0:3], dtype=np.float64)
        return np.array([*self.follower.step(grip), 0.0])
