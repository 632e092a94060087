"""The Push expert: push the block around the padded obstacle, replanning every step."""

from __future__ import annotations

from itertools import pairwise
from typing import Any

import numpy as np

from rbsl_lab.data.experts.planning import (
    _SQRT2,
    FINGER_BELOW,
    FINGER_HALF,
    Vec,
    _Controller,
    _Octagon,
    _path_around,
    _point_segment_distance,
    _polyline_length,
    _room2d,
    _table_xy,
    _toward_split,
    _unit,
)
from rbsl_lab.envs.tasks import TABLE_TOP_Z, TaskSpec


class _PushController(_Controller):
    """Push: steer the block along the quickest path around the obstacle with a point pusher.

    The block's path is planned in x-y around the obstacle grown by the block's circumscribed
    radius and the clearance (square corners), and replanned every step from where the block is.
    The closed fingers push from behind the block towards a pursuit point a few centimetres along
    that path, the grip ~0.435 m high so that the palm passes over the 8 cm obstacle. The fingers
    stick to the block, so the pusher steers by the direction it moves in (not by re-centring
    behind the block), brakes so that the sliding block stops at the goal and before turns, and,
    when the push direction turns too far, swings around the block on an arc at push height, or
    hops over the block (and over the obstacle) when that is the way. Near a face of the obstacle
    the block is pushed along it; near a table edge, not off it.
    """

    PUSH_Z = TABLE_TOP_Z + 0.035  # grip height while pushing
    STANDOFF = 0.062  # pusher distance from the block centre while getting behind it
    CONTACT = 0.041  # pusher distance from the block centre in touch (half block + half fingers)
    BRAKE = 0.008  # 2 x the block's deceleration on the table (m / step^2), with some margin
    SPEED = 0.03  # top pushing speed (m / step)
    LOOKAHEAD = 0.04  # pursuit distance along the block's path
    RECENTRE = 0.5  # share of the pusher's offset from the block's centre line corrected per step
    EDGE = 0.03  # keep the block centre this far inside the table's edges

    def __init__(self, task: TaskSpec, clearance: float, obs: dict[str, Any]) -> None:
        super().__init__(task, clearance, obs)
        self.block_half = float(task.object_half[0])
        lo, hi = _table_xy(task)
        self.keep_lo, self.keep_hi = lo + self.EDGE, hi - self.EDGE
        self.target = np.clip(self.goal[:2], self.keep_lo, self.keep_hi)
        block = np.asarray(obs["observation"][3:6], dtype=np.float64)
        # The block turns as it is pushed: plan with its circumscribed radius (square corners).
        shape = _Octagon(self.obstacle, self.obstacle_half[:2] + self.block_half * _SQRT2, clearance, bevel=0.0)
        c = min(clearance, _room2d(block, shape), _room2d(self.target, shape))
        self.shape = shape.with_clearance(max(c, 0.002))
        # The fingers (not the palm, which passes above) against the obstacle.
        self.finger_shape = _Octagon(self.obstacle, self.obstacle_half[:2] + FINGER_HALF, 0.005)
        self.hop_block_z = TABLE_TOP_Z + 2 * float(task.object_half[2]) + FINGER_BELOW + 0.015
        self.hop_obstacle_z = TABLE_TOP_Z + 2 * float(self.obstacle_half[2]) + FINGER_BELOW + 0.012
        self.phase = "approach"

    def _aim(self, block: Vec) -> tuple[Vec, float]:
        """The pursuit point ``LOOKAHEAD`` along the block's planned path, and a free run.

        The free run is how far the block may still go fast: to the goal, to the next sharp turn,
        or to the table's edge ahead.
        """
        # A block that drifted into the clearance goes on with what clearance it has left (never
        # "out" first, which would need the pusher between block and obstacle), but is steered
        # back out towards the planned clearance on the way.
        shape = self.shape
        room = _room2d(block, shape)
        outward = np.zeros(2)
        if room < shape.c:
            outward = shape.normal_at(block) * (shape.c - room)
            shape = shape.with_clearance(room)
        path = [block[:2], *_path_around(block, self.target, shape)]
        free_run = _polyline_length(path)
        if len(path) > 2:  # slow down before a turn, the more the sharper it is
            first, second = _unit(path[1] - path[0]), _unit(path[2] - path[1])
            turn = float(np.arccos(np.clip(first @ second, -1.0, 1.0)))
            free_run = min(
                free_run, float(np.linalg.norm(path[1] - path[0])) + 0.03 * (1.0 - turn / np.pi * 2.0) + 0.01
            )
        heading = _unit(path[1] - path[0])
        for axis in range(2):  # the table's edge ahead
            if heading[axis] < -0.3:
                free_run = min(free_run, (block[axis] - self.keep_lo[axis]) / -heading[axis] + 0.01)
            elif heading[axis] > 0.3:
                free_run = min(free_run, (self.keep_hi[axis] - block[axis]) / heading[axis] + 0.01)
        aim = path[-1]
        walked = 0.0
        for a, b in pairwise(path):
            leg = float(np.linalg.norm(b - a))
            if walked + leg >= self.LOOKAHEAD:
                aim = a + (b - a) * ((self.LOOKAHEAD - walked) / max(leg, 1e-9))
                break
            walked += leg
        return aim + outward, free_run

    def act(self, obs: dict[str, Any]) -> Vec:
        o = obs["observation"]
        grip = np.asarray(o[0:3], dtype=np.float64)
        block = np.asarray(o[3:6], dtype=np.float64)
        to_goal = float(np.linalg.norm(self.target - block[:2]))
        if to_goal < (0.035 if self.phase == "done" else 0.02):  # there: back off a little and wait
            self.phase = "done"
            away = _unit(grip[:2] - block[:2])
            return _toward_split(grip, block[:2] + away * self.STANDOFF, self.PUSH_Z, vmax=0.5)
        aim, left = self._aim(block)
        d = self._feasible_direction(block, self._on_table(block, _unit(aim - block[:2])))
        rel = grip[:2] - block[:2]
        along = float(rel @ d)
        lat = float(rel @ np.array([-d[1], d[0]]))
        low = grip[2] < self.PUSH_Z + 0.02
        if -0.09 < along < -0.025 and abs(lat) < (0.035 if self.phase == "push" else 0.015) and low:
            self.phase = "push"
            # The block slides on after a push: brake so that it stops at the goal.
            step = min(self.SPEED, float(np.sqrt(self.BRAKE * max(left - 0.01, 0.0))))
            # The fingers stick to the block, which goes where they go: steer by moving the
            # pusher along d (not by re-centring it behind the block), pressing to stay in touch.
            # Off the centre line (the path turned), slide back onto it, pressing less.
            side = float(np.sign(lat) * max(abs(lat) - 0.01, 0.0))
            press = 0.0 if side == 0.0 else 0.004
            perp = np.array([-d[1], d[0]])
            closing = float(np.clip(-(along + self.CONTACT - press), -0.01, 0.01))  # no kicks
            target_xy = grip[:2] + d * (step + closing) - perp * side * self.RECENTRE
            return _toward_split(grip, target_xy, self.PUSH_Z)
        self.phase = "approach"
        return self._get_behind(grip, block, d)

    def _on_table(self, block: Vec, d: Vec) -> Vec:
        """``d`` without its outward part where the block is near a table edge."""
        d = d.copy()
        for axis in range(2):
            if block[axis] < self.keep_lo[axis] and d[axis] < 0.3:
                d[axis] = 0.3
            elif block[axis] > self.keep_hi[axis] and d[axis] > -0.3:
                d[axis] = -0.3
        return _unit(d)

    def _feasible_direction(self, block: Vec, d: Vec) -> Vec:
        """``d`` turned as little as possible so that the pusher's place behind the block is free.

        Next to a face of the obstacle the block can only be pushed along it.
        """
        for k in range(10):
            for sign in (1.0, -1.0) if k else (1.0,):
                ang = sign * k * np.pi / 18
                c, s = np.cos(ang), np.sin(ang)
                dk = np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
                if not self.finger_shape.contains(block[:2] - dk * self.STANDOFF):
                    return dk
        return d

    def _get_behind(self, grip: Vec, block: Vec, d: Vec) -> Vec:
        """Move the pusher to the standoff point behind the block (push direction ``d``)."""
        pre = block[:2] - d * self.STANDOFF
        rel = grip[:2] - block[:2]
        dist = float(np.linalg.norm(rel))
        phi_g = float(np.arctan2(rel[1], rel[0]))
        phi_d = float(np.arctan2(-d[1], -d[0]))
        dphi = (phi_d - phi_g + np.pi) % (2 * np.pi) - np.pi
        low = grip[2] < self.PUSH_Z + 0.02
        if dist < 0.1 and abs(dphi) < np.pi / 2 and low:
            # Swing around the block at push height, first backing off if touching it.
            if dist < self.STANDOFF - 0.006:
                return _toward_split(grip, block[:2] + _unit(rel) * (self.STANDOFF + 0.004), self.PUSH_Z)
            phi = phi_g + float(np.clip(dphi, -0.7, 0.7))
            radius = max(self.STANDOFF, min(dist, 0.08))
            target_xy = block[:2] + radius * np.array([np.cos(phi), np.sin(phi)])
            if not self.finger_shape.contains(target_xy):
                return _toward_split(grip, target_xy, self.PUSH_Z, full_speed=True)
        # Go there directly, hopping over the block or the obstacle if the way crosses them:
        # rise first only next to what is in the way, else rise (or sink) while moving.
        gap = float(np.linalg.norm(pre - grip[:2]))
        near_block = _point_segment_distance(block[:2], grip[:2], pre) < self.block_half + FINGER_HALF + 0.012
        over_obstacle = self.finger_shape.segment(grip[:2], pre) is not None or self.finger_shape.contains(grip[:2])
        if gap > 0.02 and (near_block or over_obstacle):
            z_hop = self.hop_obstacle_z if over_obstacle else self.hop_block_z
            close = (near_block and dist < 0.08) or self.finger_shape.grown(0.035).contains(grip[:2])
            if grip[2] < z_hop - 0.01 and close:
                return _toward_split(grip, grip[:2], z_hop + 0.01)
            return _toward_split(grip, pre, z_hop, full_speed=True)
        return _toward_split(grip, pre, self.PUSH_Z, full_speed=gap > 0.04)
