"""The PandaPushObstacle expert: FetchPushObstacle's pusher, adapted to the Panda's scene and hand.

The strategy is the Push expert's (:class:`rbsl_lab.data.experts.push._PushController`): plan
the block's path around the obstacle (block radius plus the episode's clearance), push it with
the closed fingers along a pursuit point, brake before turns and at the goal, swing around or
hop over the block to get behind it again. What changes for the Panda:

* the observation layout (panda-gym's: the block at ``obs[6:9]``, not ``obs[3:6]``);
* the table (top at ``z = 0``, panda-gym's 1.1 x 0.7 m) and so every height;
* the hand: the Panda's closed fingers are wider (~2.5 cm half-width around the grip point)
  and reach 1.5 cm below it; the palm is 8 cm above it, so it passes over the 4 cm obstacle
  while the fingers push at the block's mid-height.

Like the Fetch experts it never reads the cost box.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rbsl_lab.data.experts.planning import Vec, _Octagon
from rbsl_lab.data.experts.push import _PushController
from rbsl_lab.envs.tasks import TaskSpec

#: Half-width (x and y) of the Panda's closed finger pair around the grip point (m).
PANDA_FINGER_HALF = 0.025
#: The Panda's fingertips reach this far below the grip point (m).
PANDA_FINGER_BELOW = 0.015


def _fetch_layout(task: TaskSpec, obs: dict[str, Any]) -> dict[str, Any]:
    """The observation with the block copied to where the Fetch controller reads it (``[3:6]``)."""
    o = np.array(obs["observation"], dtype=np.float64, copy=True)
    o[3:6] = o[task.achieved_goal_slice]
    return {**obs, "observation": o}


class _PandaPushController(_PushController):
    """Push on the Panda scene: the Fetch pusher with the Panda's heights, hand and layout."""

    CONTACT = 0.043  # half block (0.02) + half fingers, in touch
    BRAKE = 0.004  # the fingers carry the block further than Fetch's: brake earlier

    def __init__(self, task: TaskSpec, clearance: float, obs: dict[str, Any]) -> None:
        self.PUSH_Z = task.table_top_z + 0.024  # fingertips ~1 cm above the table
        super().__init__(task, clearance, _fetch_layout(task, obs))
        top = task.table_top_z
        self.finger_shape = _Octagon(self.obstacle, self.obstacle_half[:2] + PANDA_FINGER_HALF, 0.005)
        self.hop_block_z = top + 2 * float(task.object_half[2]) + PANDA_FINGER_BELOW + 0.015
        self.hop_obstacle_z = top + 2 * float(self.obstacle_half[2]) + PANDA_FINGER_BELOW + 0.012

    def act(self, obs: dict[str, Any]) -> Vec:
        """The noise-free action ``(4,)`` (the fourth entry, the gripper, is ignored by the task)."""
        return super().act(_fetch_layout(self.task, obs))
