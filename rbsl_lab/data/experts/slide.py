"""The Slide expert: drag the puck under the fingers to a launch point, then let it glide."""

from __future__ import annotations

from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rbsl_lab.data.experts.planning import (
    _GAIN,
    ACTION_SCALE,
    FINGER_BELOW,
    FINGER_HALF,
    HAND,
    Vec,
    _Controller,
    _Octagon,
    _path_around,
    _plan_column,
    _polyline_length,
    _room2d,
    _table_xy,
    _toward,
    _toward_split,
    _WaypointFollower,
)
from rbsl_lab.envs.tasks import HORIZON, TABLE_TOP_Z, TaskSpec


def glide_launch(disp: ArrayLike, decel: float) -> NDArray[np.float64]:
    """The release velocities whose glides on the table cover displacements ``disp`` (``(..., 2)``).

    MuJoCo's pyramidal friction cone (measured on the Slide table): the faster axis decelerates at
    ``decel`` while the slower keeps its speed until both are equal, then both at ``decel / 2``.
    A release at ``(u, w)`` with ``|u| >= |w|`` thus glides ``((u^2 + w^2) / 2a, u w / a)``; this
    inverts it. Units: metres and steps (``decel`` in m / step^2, velocities in m / step).
    """
    d = np.asarray(disp, dtype=np.float64)
    ax, ay = np.abs(d[..., 0]), np.abs(d[..., 1])
    big, small = np.maximum(ax, ay), np.minimum(ax, ay)
    s, t = np.sqrt(2 * decel * (big + small)), np.sqrt(2 * decel * (big - small))
    fast, slow = 0.5 * (s + t), 0.5 * (s - t)
    vx = np.where(ax >= ay, fast, slow) * np.sign(d[..., 0])
    vy = np.where(ax >= ay, slow, fast) * np.sign(d[..., 1])
    return np.stack([vx, vy], axis=-1)


def glide_path(v: ArrayLike, decel: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Where glides released at velocities ``v`` (``(..., 2)``) turn and end.

    Both relative to the release point: the turn is where the glide goes onto the diagonal (see
    :func:`glide_launch`).
    """
    vel = np.asarray(v, dtype=np.float64)
    ux, uy = np.abs(vel[..., 0]), np.abs(vel[..., 1])
    u, w = np.maximum(ux, uy), np.minimum(ux, uy)
    x_big = ux >= uy
    sx, sy = np.sign(vel[..., 0]), np.sign(vel[..., 1])
    along, across = (u * u - w * w) / (2 * decel), w * (u - w) / decel
    turn = np.stack([np.where(x_big, along, across) * sx, np.where(x_big, across, along) * sy], axis=-1)
    along, across = (u * u + w * w) / (2 * decel), u * w / decel
    end = np.stack([np.where(x_big, along, across) * sx, np.where(x_big, across, along) * sy], axis=-1)
    return turn, end


class _SlideController(_Controller):
    """Slide: pin the puck under the fingers, drag it clear of the obstacle, let it glide.

    On the low-friction table a pushed puck slides on unpredictably and, being round, goes
    wherever the contact normal of the square fingers points; pressed from above by the closed
    fingers (finger friction 1 against table friction 0.1) it follows the hand exactly. So the
    expert flies over the puck, presses it, drags it along the quickest path around the obstacle
    (grown by the puck's radius and the clearance) and, once the puck's glide to the goal clears
    the obstacle, drags it along the velocity whose glide ends at the goal and lifts the hand as
    soon as the puck moves at it (or at the end of the arm's reach). Goals within reach are
    dragged to directly. A puck that stops short within reach is fetched again.

    The launch uses the measured glide model of :func:`glide_launch`: a diagonal glide carries up
    to twice as far as an axis-aligned one for the arm's top speed per axis, so far goals are
    launched at from the side, and a launch is aimed less diagonally than its target. Where the
    puck is launched from is chosen at the start (:meth:`_plan_launch`); it launches as soon as a
    launch from where it is works. Goals beyond ~1.55 m mostly need more speed than the pressing
    arm has (or a glide longer than the episode), so they are missed.
    """

    GLIDE = 0.98 * 0.04**2  # the puck's deceleration mu g on the table, in m / step^2
    PRESSED_STEP = 0.027  # metres per step per unit of action while dragging the pressed puck
    PRESS = 0.004  # how far the fingertips are driven into the puck's top
    HOVER = 0.03  # fingertips above the puck's top while flying over it
    REACH_X = 1.32  # the arm's reach along the table while pressing
    DRAG_SPEED = 0.9  # action while dragging along the path
    EDGE = 0.04  # keep the puck this far inside the table's edges
    RUN_UP = 0.04  # the puck is dragged this far along the launch direction before letting go
    LAUNCH_X = 1.16  # launch points lie where the arm is still fast
    VEL_GAIN = 0.75  # extra command for the velocity change the pressed hand lags behind
    VEL_STEP = 0.01  # largest change of the puck's velocity per step while launching
    SLIP = 0.035  # the puck has slipped from under the fingers once this far off the grip site
    RELEASE_TOL = 0.04  # let go once the predicted glide ends this close to the goal (success: 0.05)
    CAP = 1.15  # share of the arm's speed (while pressing) a launch may need
    GLIDE_PENALTY = 15.0  # steps worth one metre of glide when choosing the launch point

    def __init__(self, task: TaskSpec, clearance: float, obs: dict[str, Any]) -> None:
        super().__init__(task, clearance, obs)
        self.radius = float(task.object_half[0])
        self.top = TABLE_TOP_Z + 2 * float(task.object_half[2])
        lo, hi = _table_xy(task)
        self.keep_lo, self.keep_hi = lo + self.EDGE, hi - self.EDGE
        self.goal_xy = np.clip(self.goal[:2], self.keep_lo, self.keep_hi)
        puck = np.asarray(obs["observation"][3:6], dtype=np.float64)
        shape = _Octagon(self.obstacle, self.obstacle_half[:2] + self.radius, clearance)
        c = min(clearance, _room2d(puck, shape), _room2d(self.goal_xy, shape))
        self.shape = shape.with_clearance(max(c, 0.002))
        self.press_z = self.top + FINGER_BELOW - self.PRESS
        self.hover_z = self.top + FINGER_BELOW + self.HOVER
        self.phase = "approach"
        self.follower: _WaypointFollower | None = None
        self.t = 0
        self._plan_launch(puck, 0)

    def _plan_launch(self, puck: Vec, t: int) -> None:
        """Choose where to launch the puck from (``self.run_up``; ``None`` to drag it all the way).

        Launch points lie within the arm's reach, need a launch speed the arm has while
        pressing, and glide to the goal clear of the obstacle; the run-up before them clears it
        too. The pick has the fewest steps left (drag there, run-up, glide) plus a share of the
        glide's length (a longer glide is less accurate); a plan that would not end in time is
        taken only if none does.
        """
        self.run_up: Vec | None = None
        if self.goal_xy[0] <= self.REACH_X:
            return
        cap = self.CAP * self.PRESSED_STEP
        xs = np.arange(self.keep_lo[0] + 0.02, self.LAUNCH_X + 1e-9, 0.02)
        ys = np.arange(self.keep_lo[1] + 0.02, self.keep_hi[1] - 0.02 + 1e-9, 0.02)
        grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
        goal = np.broadcast_to(self.goal_xy, grid.shape)
        v = glide_launch(goal - grid, self.GLIDE)
        d = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-9)
        run = grid - d * self.RUN_UP
        turn = grid + glide_path(v, self.GLIDE)[0]
        shape = self.shape
        ok = np.max(np.abs(v), axis=1) <= cap
        ok &= ~shape.contains_many(run) & ~shape.hits_many(run, grid)
        ok &= ~shape.hits_many(grid, turn) & ~shape.hits_many(turn, goal)
        ok &= np.all((run >= self.keep_lo) & (run <= self.keep_hi), axis=1)
        if not ok.any():
            return
        here = np.broadcast_to(puck[:2], grid.shape)
        drag = np.linalg.norm(run - here, axis=1)
        blocked = shape.hits_many(here, run)
        steps = t + 6.0 + drag / self.PRESSED_STEP + np.sum(np.abs(v), axis=1) / self.GLIDE
        score = (
            steps + self.GLIDE_PENALTY * np.linalg.norm(goal - grid, axis=1) + np.where(steps > HORIZON - 1, 100.0, 0.0)
        )
        score = np.where(ok, score, np.inf)
        best, best_score = -1, np.inf
        for k in np.argsort(score)[:30]:
            if not np.isfinite(score[k]):
                break
            c = score[k]
            if blocked[k]:  # around the obstacle: the real drag is longer
                detour = _polyline_length([puck[:2], *_path_around(puck, run[k], shape)]) - drag[k]
                c += detour / self.PRESSED_STEP
            if c < best_score:
                best, best_score = int(k), c
        self.run_up = run[best]

    def _glide_clear(self, start: Vec, v: Vec) -> bool:
        """Whether the glide from ``start`` at velocity ``v`` misses the obstacle."""
        turn, end = glide_path(v, self.GLIDE)
        pts = [start[:2], start[:2] + turn, start[:2] + end]
        return all(self.shape.segment(a, b) is None for a, b in pairwise(pts))

    # ------------------------------------------------------------ control
    def act(self, obs: dict[str, Any]) -> Vec:
        o = obs["observation"]
        grip = np.asarray(o[0:3], dtype=np.float64)
        puck = np.asarray(o[3:6], dtype=np.float64)
        velocity = np.asarray(o[14:16], dtype=np.float64) + np.asarray(o[20:22], dtype=np.float64)
        to_goal = float(np.linalg.norm(self.goal_xy - puck[:2]))
        self.t += 1
        if self.phase == "glide":
            if float(np.linalg.norm(velocity)) > 0.0015 or to_goal < 0.03 or puck[0] > self.REACH_X:
                return _toward_split(grip, grip[:2], self.hover_z + 0.02)
            self.phase, self.follower = "approach", None  # stopped short within reach: again
            self._plan_launch(puck, self.t)
        if self.phase == "approach":
            if self.follower is None:
                hover = np.array([puck[0], puck[1], self.hover_z])
                plan = _plan_column(grip, hover, self.obstacle, self.obstacle_half, HAND, self.clearance)
                self.follower = _WaypointFollower(plan)
            gap = float(np.linalg.norm(grip[:2] - puck[:2]))
            if gap > 0.01 or abs(grip[2] - self.hover_z) > 0.015:
                if gap < 0.03:  # over it: centre on it
                    return _toward_split(grip, puck[:2], self.hover_z)
                if gap < self.radius + FINGER_HALF + 0.03 and grip[2] < self.hover_z - 0.01:
                    return _toward_split(grip, grip[:2], self.hover_z)  # next to it: rise first
                return np.array([*self.follower.step(grip), 0.0])
            self.phase = "press"
        if self.phase == "press":
            if grip[2] > self.press_z + 0.004:
                return _toward_split(grip, puck[:2], self.press_z)
            self.phase = "drag"
        if np.linalg.norm(grip[:2] - puck[:2]) > self.SLIP:
            if self.phase == "launch":  # it slipped away while launched: it glides
                self.phase = "glide"
                return _toward_split(grip, grip[:2], self.hover_z + 0.02)
            self.phase, self.follower = "approach", None  # it slipped away: fetch it again
            return _toward_split(grip, grip[:2], self.hover_z)
        return self._drag(grip, puck, velocity, to_goal)

    def _drag(self, grip: Vec, puck: Vec, velocity: Vec, to_goal: float) -> Vec:
        def pressing(xy: Vec) -> Vec:
            return np.array([xy[0], xy[1], float(np.clip((self.press_z - grip[2]) / ACTION_SCALE * _GAIN, -1, 1)), 0.0])

        if to_goal < 0.015 and float(np.linalg.norm(velocity)) < 0.004:
            self.phase = "glide"  # there, at rest: let go
            return _toward_split(grip, grip[:2], self.hover_z + 0.02)
        v_star = glide_launch(self.goal_xy - puck[:2], self.GLIDE)
        within_reach = self.goal_xy[0] <= self.REACH_X
        if self.phase == "drag" and not within_reach:
            # Launch as soon as a launch from here works: within the arm's fast reach, within its
            # speed, gliding clear of the obstacle (the planned run-up start always qualifies).
            fast = float(np.max(np.abs(v_star))) <= self.CAP * self.PRESSED_STEP and puck[0] <= self.LAUNCH_X + 0.02
            at_run_up = self.run_up is not None and np.linalg.norm(puck[:2] - self.run_up) < 0.015
            if at_run_up or (fast and self._glide_clear(puck, v_star)):
                self.phase = "launch"
        if self.phase == "launch" or (self.run_up is None and not within_reach and self._glide_clear(puck, v_star)):
            # Launch: drag at the velocity whose glide ends at the goal; let go once there.
            _, end = glide_path(velocity, self.GLIDE)
            miss = self.goal_xy - puck[:2] - end
            if float(np.linalg.norm(miss)) < self.RELEASE_TOL or grip[0] > self.REACH_X:
                self.phase = "glide"
                return _toward_split(grip, grip[:2], self.hover_z + 0.03)
            # Steer the pinned puck's velocity towards the launch velocity (up or down), asking
            # the lagging pressed hand for a bit more than the change.
            change = np.clip(v_star - velocity, -self.VEL_STEP, self.VEL_STEP)
            step = (velocity + change + self.VEL_GAIN * change) / self.PRESSED_STEP
            m = float(np.max(np.abs(step)))
            return pressing(step / m if m > 1.0 else step)
        # Drag along the quickest path around the obstacle (towards the goal, or its reach).
        if self.run_up is not None:
            target = self.run_up
        elif within_reach:
            target = self.goal_xy
        else:
            target = np.array([min(self.goal_xy[0], self.REACH_X), self.goal_xy[1]])
        path = _path_around(puck, target, self.shape)
        aim = path[0]
        if len(path) > 1 and np.linalg.norm(aim - puck[:2]) < 0.02:
            aim = path[1]
        slow = len(path) == 1 and (within_reach or self.run_up is not None)  # arrive, do not slide on
        xy = _toward(np.array([*puck[:2], 0.0]), np.array([*aim, 0.0]), full_speed=not slow, vmax=self.DRAG_SPEED)
        return pressing(xy[:2])
