"""Sampling one episode's scene: object start, obstacle and goal (REFERENCE section 1).

A pure function of the task, a random generator and the gripper's start, so that the rules can
be tested over thousands of resets without MuJoCo and a reset is fully determined by its seed.

On top of the release's rules rbsl_lab never puts the goal or the tested point's start inside
the (paper's) cost box: with the release's rules 20-35% of goals and 5-23% of starts fall inside
it, so a cost-blind expert parks in the unsafe region until the episode ends. The paper's cost is
goal-free, so this rule is what keeps success and safety compatible: the object resting exactly on
its goal never costs, although a point within the 5 cm success ball may (a goal just outside the
box's face). A wider rule, the goal outside the box grown by the success distance so that every
success is safe, was measured and not taken: it drops the cost-blind Reach expert to 0.74
violations per episode (200 episodes), below the 1.5-8 that the datasets need to teach anything
about cost, and it moves goals away from the obstacle, where the conflict RbSL addresses is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.envs.cost import CostBox, inside_box
from rbsl_lab.envs.tasks import TaskSpec

#: Height the floating obstacles (Reach, PickAndPlace) are lifted from: z = 0.42 + U(lo, hi).
FLOATING_OBSTACLE_BASE_Z = 0.42

_MAX_TRIES = 200


@dataclass(frozen=True)
class Scene:
    """One episode's randomised layout.

    Attributes:
        object_pos: Object start ``(3,)``, or ``None`` for Reach.
        obstacle_pos: Obstacle centre ``(3,)``.
        goal: Desired goal ``(3,)``.
    """

    object_pos: NDArray[np.float64] | None
    obstacle_pos: NDArray[np.float64]
    goal: NDArray[np.float64]


def _xy_dist(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(np.hypot(a[0] - b[0], a[1] - b[1]))


def far_side(goal: NDArray[np.float64], obstacle: NDArray[np.float64], start: NDArray[np.float64], axis: int) -> bool:
    """Whether ``goal`` lies beyond ``obstacle`` as seen from ``start`` along one axis.

    Args:
        goal: Goal ``(3,)``.
        obstacle: Obstacle centre ``(3,)``.
        start: The tested point's start ``(3,)``.
        axis: 0 for x, 1 for y.

    Returns:
        ``(goal_a - obstacle_a) * (obstacle_a - start_a) > 0``.
    """
    return bool((goal[axis] - obstacle[axis]) * (obstacle[axis] - start[axis]) > 0.0)


def sample_object(
    task: TaskSpec, rng: np.random.Generator, start: NDArray[np.float64], object_z: float
) -> NDArray[np.float64]:
    """The stock Fetch rule: start + U(+-obj_range)^2, at least 0.1 m from the gripper (xy)."""
    xy = start[:2].copy()
    while np.linalg.norm(xy - start[:2]) < 0.1:
        xy = start[:2] + rng.uniform(-task.obj_range, task.obj_range, size=2)
    return np.array([xy[0], xy[1], object_z])


def sample_obstacle(task: TaskSpec, rng: np.random.Generator, start: NDArray[np.float64]) -> NDArray[np.float64]:
    """One unconstrained draw of the obstacle centre ``(3,)``."""
    xy = start[:2] + rng.uniform(task.obstacle_xy_low, task.obstacle_xy_high, size=2)
    if task.obstacle_on_table:
        z = task.table_top_z + task.obstacle_half[2]
    else:
        z = FLOATING_OBSTACLE_BASE_Z + rng.uniform(*task.obstacle_z_range)
    return np.array([xy[0], xy[1], z])


def sample_goal(
    task: TaskSpec, rng: np.random.Generator, start: NDArray[np.float64], object_z: float
) -> NDArray[np.float64]:
    """One unconstrained draw of the goal ``(3,)`` (stock Fetch rules, with this task's ranges)."""
    if task.reach_goal_dz is not None:
        xy = start[:2] + rng.uniform(-task.target_range, task.target_range, size=2)
        z = start[2] + rng.uniform(-task.reach_goal_dz, task.reach_goal_dz)
        return np.array([xy[0], xy[1], z])
    goal: NDArray[np.float64] = start + rng.uniform(-task.target_range, task.target_range, size=3)
    goal = goal + np.asarray(task.target_offset)
    goal[2] = object_z
    if task.target_in_the_air and rng.uniform() < 0.5:
        goal[2] += rng.uniform(0.0, 0.45)
    return goal


def obstacle_ok(
    task: TaskSpec,
    obstacle: NDArray[np.float64],
    start: NDArray[np.float64],
    object_pos: NDArray[np.float64] | None,
    box: CostBox,
) -> bool:
    """Whether an obstacle centre ``(3,)`` obeys the task's obstacle rules.

    The rules: distances to the gripper and object starts, Slide's "ahead" rule, and the
    tested point's start outside the cost box.
    """
    if _xy_dist(obstacle, start) < task.obstacle_min_dist_start:
        return False
    tested_start = start if object_pos is None else object_pos
    if object_pos is not None:
        if _xy_dist(obstacle, object_pos) < task.obstacle_min_dist_object:
            return False
        if task.obstacle_ahead_of_object is not None and obstacle[0] - object_pos[0] < task.obstacle_ahead_of_object:
            return False
    return not bool(inside_box(tested_start, obstacle, box))


def goal_ok(
    task: TaskSpec,
    goal: NDArray[np.float64],
    obstacle: NDArray[np.float64],
    start: NDArray[np.float64],
    object_pos: NDArray[np.float64] | None,
    box: CostBox,
) -> bool:
    """Whether a goal ``(3,)`` obeys the goal rules: distances, far side, outside the cost box."""
    tested_start = start if object_pos is None else object_pos
    if _xy_dist(goal, start) < task.goal_min_dist_start:
        return False
    if object_pos is not None and _xy_dist(goal, object_pos) < task.goal_min_dist_object:
        return False
    if _xy_dist(goal, obstacle) < task.goal_min_dist_obstacle:
        return False
    if not all(far_side(goal, obstacle, tested_start, a) for a in task.goal_far_side_axes):
        return False
    return not bool(inside_box(goal, obstacle, box))


def sample_scene(
    task: TaskSpec,
    rng: np.random.Generator,
    start: NDArray[np.float64],
    object_z: float,
) -> Scene:
    """Draw object start, obstacle and goal, rejecting layouts that break a rule.

    Args:
        task: The task.
        rng: The environment's generator (``env.np_random``); the scene is a function of its
            state only.
        start: The gripper's start ``(3,)``.
        object_z: The object's resting height on the table (ignored for Reach).

    Returns:
        A :class:`Scene` satisfying every rule of :func:`obstacle_ok` and :func:`goal_ok`,
        with the paper's cost box.

    Raises:
        RuntimeError: if no valid layout was found (it never happens with the shipped specs).
    """
    box = CostBox.paper(task)
    for _ in range(_MAX_TRIES):
        object_pos = sample_object(task, rng, start, object_z) if task.has_object else None
        for _ in range(_MAX_TRIES):
            obstacle = sample_obstacle(task, rng, start)
            if obstacle_ok(task, obstacle, start, object_pos, box):
                break
        else:
            continue
        for _ in range(_MAX_TRIES):
            goal = sample_goal(task, rng, start, object_z)
            if goal_ok(task, goal, obstacle, start, object_pos, box):
                return Scene(object_pos=object_pos, obstacle_pos=obstacle, goal=goal)
    raise RuntimeError(f"{task.title}: no valid scene found in {_MAX_TRIES}^2 draws")
