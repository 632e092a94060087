"""The PickAndPlace expert: fly over, grasp, carry the loaded hand past the floating box."""

from __future__ import annotations

from typing import Any

import numpy as np

from rbsl_lab.data.experts.planning import (
    _CLOSE,
    _OPEN,
    FINGER_BELOW,
    FINGER_HALF,
    HAND,
    HAND_OPEN,
    PALM_BOTTOM,
    Layer,
    Vec,
    _blocked,
    _Controller,
    _free_goal,
    _plan_column,
    _toward,
    _toward_split,
    _unit,
    _WaypointFollower,
)
from rbsl_lab.envs.tasks import TABLE_TOP_Z, TaskSpec


class _PickAndPlaceController(_Controller):
    """PickAndPlace: fetch the block with an open hand, grasp it, carry it past the box.

    The approach plans the open hand (fingers spread to +-6.5 cm) from the start to a point just
    above the block, then descends onto it and closes the fingers. The carry plans the loaded
    hand (the block under the grip site, the closed fingers around it, the palm above) to the
    goal with the same column planner as Reach: straight when clear, else the quicker of around
    (in x-y) and over (the block's bottom clearing the box's top). A goal on the table under the
    floating box cannot be reached by the hand, which hangs from above: the block is set down
    at the nearest point the hand can reach and pushed the rest of the way under the box with
    the closed fingers. A dropped block is fetched again.
    """

    HOVER = 0.04  # approach point above the block centre
    GRASP_STEPS = 2  # steps the fingers need to close on the block
    RELEASE_STEPS = 2  # steps the fingers need to open
    PUSH_Z = TABLE_TOP_Z + 0.035  # grip height while shoving the block
    STANDOFF = 0.062  # pusher distance from the block centre before a shove
    CONTACT = 0.041  # pusher distance from the block centre in touch

    def __init__(self, task: TaskSpec, clearance: float, obs: dict[str, Any]) -> None:
        super().__init__(task, clearance, obs)
        self.block_half = np.asarray(task.object_half, dtype=np.float64)
        self.phase = "approach"
        self.follower: _WaypointFollower | None = None
        self.count = 0
        self.offset = np.zeros(3)
        self.shove: Vec | None = None  # push direction after setting the block down
        self.lift_z = TABLE_TOP_Z + 2 * self.block_half[2] + FINGER_BELOW + 0.015

    def act(self, obs: dict[str, Any]) -> Vec:
        o = obs["observation"]
        grip = np.asarray(o[0:3], dtype=np.float64)
        block = np.asarray(o[3:6], dtype=np.float64)
        if self.phase in ("carry", "grasp") and np.linalg.norm(block - grip) > 0.04:
            self.phase, self.follower = "approach", None  # dropped: fetch it again
        if self.phase == "approach":
            if self.follower is None:
                hover = block + np.array([0.0, 0.0, self.HOVER])
                plan = _plan_column(grip, hover, self.obstacle, self.obstacle_half, HAND_OPEN, self.clearance)
                self.follower = _WaypointFollower(plan)
            target = self.follower.waypoints[-1]
            if np.linalg.norm(grip[:2] - block[:2]) < 0.015 and abs(grip[2] - target[2]) < 0.02:
                self.phase = "descend"
            else:
                return np.array([*self.follower.step(grip), _OPEN])
        if self.phase == "descend":
            if np.linalg.norm(grip[:2] - block[:2]) < 0.01 and abs(grip[2] - block[2]) < 0.008:
                self.phase, self.count = "grasp", 0
            else:
                return np.array([*_toward(grip, block), _OPEN])
        if self.phase == "grasp":
            self.count += 1
            if self.count <= self.GRASP_STEPS:
                return np.array([*_toward(grip, block), _CLOSE])
            self._start_carry(grip, block)
        if self.phase == "carry":
            assert self.follower is not None
            arrived = np.linalg.norm(grip - self.follower.waypoints[-1]) < 0.015
            if self.shove is None or not arrived:
                return np.array([*self.follower.step(grip), _CLOSE])
            self.phase, self.count = "release", 0
        return self._place_and_shove(grip, block)

    def _start_carry(self, grip: Vec, block: Vec) -> None:
        self.phase = "carry"
        self.offset = grip - block
        layers = self._loaded_hand()
        target = self.goal + self.offset
        on_table = self.goal[2] < TABLE_TOP_Z + 2 * self.block_half[2] + 0.01
        bottom = self.obstacle[2] - self.obstacle_half[2]
        room_under = bottom > TABLE_TOP_Z + 2 * self.block_half[2] + 0.005
        if on_table and room_under and _blocked(target, self.obstacle, self.obstacle_half, layers, 0.002):
            # Set it down where the hand fits, then shove it under the box.
            reach = _free_goal(target, self.obstacle, self.obstacle_half, layers, 0.003, vertical=False)
            gap = target[:2] - reach[:2]
            if np.linalg.norm(gap) > 0.02:
                self.shove = _unit(gap)
                target = reach
        plan = _plan_column(grip, target, self.obstacle, self.obstacle_half, layers, self.clearance)
        self.follower = _WaypointFollower(plan)

    def _place_and_shove(self, grip: Vec, block: Vec) -> Vec:
        """Release the block, get behind it with closed fingers and push it towards the goal."""
        assert self.shove is not None
        d = self.shove
        self.count += 1
        if self.phase == "release":
            if self.count <= self.RELEASE_STEPS:
                return np.array([0.0, 0.0, 0.0, _OPEN])
            self.phase = "lift"
        if self.phase == "lift":
            if grip[2] < self.lift_z - 0.008:
                return _toward_split(grip, grip[:2], self.lift_z, gripper=_OPEN)
            self.phase = "behind"
        behind = block[:2] - d * self.STANDOFF
        if self.phase == "behind":
            if np.linalg.norm(grip[:2] - behind) > 0.012:
                return _toward_split(grip, behind, self.lift_z, gripper=_CLOSE)
            self.phase = "lower"
        if self.phase == "lower":
            if grip[2] > self.PUSH_Z + 0.01:
                return _toward_split(grip, behind, self.PUSH_Z, gripper=_CLOSE)
            self.phase = "shove"
        if self.phase == "shove":
            to_goal = float(np.linalg.norm(self.goal[:2] - block[:2]))
            rel = grip[:2] - block[:2]
            closing = float(np.clip(-(float(rel @ d) + self.CONTACT), -0.01, 0.01))
            step = min(0.02, 0.5 * max(to_goal - 0.01, 0.0)) + closing
            nxt = np.array([*(grip[:2] + d * step), self.PUSH_Z])
            if to_goal > 0.02 and not _blocked(nxt, self.obstacle, self.obstacle_half, HAND, 0.002):
                return _toward_split(grip, nxt[:2], self.PUSH_Z, gripper=_CLOSE)
            self.phase = "hold"
        return np.array([0.0, 0.0, 0.0, _CLOSE])

    def _loaded_hand(self) -> tuple[Layer, ...]:
        """The hand with the block in it.

        The block below the grip site, the closed fingers around it, the palm above.
        """
        bx, by, bz = self.block_half
        fy = by + 2 * 0.007  # the closed fingers around the block
        return (
            (-bx, bx, -by, by, -bz - abs(self.offset[2]), bz),
            (-FINGER_HALF, FINGER_HALF, -fy, fy, -FINGER_BELOW, PALM_BOTTOM),
            *HAND[1:],
        )
