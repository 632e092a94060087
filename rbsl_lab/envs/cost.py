"""The safety cost: is the tested point inside the obstacle's cost box?

The paper (section V-A) defines

    c(s) = 1  if  |p_i - o_i| - L_i <= eps  for every tested axis i,  else 0,

where ``p`` is the tested point (the grip site for Reach, the object for the other tasks),
``o`` the obstacle centre, ``L_i`` the sum of obstacle and object half-extents along ``i`` and
``eps = 0.05``. (The paper writes ``1(s not in O)``; that is a typo, the cost is 1 *inside* the
box.) The cost is a function of the state alone: no goal enters it, so it is the same under any
relabelled goal (eq. 6).

The authors' release builds a smaller box (it halves MuJoCo's half-extents once more) with
per-task margins, and on Reach and PickAndPlace a point already within the success distance of
the goal costs nothing there; it is available as ``CostBox.release(task)``. Only that box
needs the goal.

Everything here is a pure, vectorised numpy function of positions, so the same code labels
environment steps, relabelled goals and whole datasets.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rbsl_lab.envs.tasks import PAPER_COST_EPS, SUCCESS_DISTANCE, TaskSpec

#: The two cost-box definitions: the paper's (default) and the authors' release.
CostVariant = Literal["paper", "release"]
COST_VARIANTS: tuple[str, ...] = ("paper", "release")


@dataclass(frozen=True)
class CostBox:
    """An axis-aligned cost region around the obstacle centre.

    Attributes:
        half_width: Per-axis half-width ``(3,)`` of the region, ``L_i + eps``.
        axes: Which axes are tested ``(3,)``; an untested axis always counts as inside.
        exclude_at_goal: If true, a point within ``success_distance`` of the goal costs 0 (the
            release's rule on Reach and PickAndPlace; never the paper's).
        success_distance: The task's success threshold (0.05 m).
        variant: ``"paper"`` or ``"release"``, for display.
    """

    half_width: tuple[float, float, float]
    axes: tuple[bool, bool, bool]
    exclude_at_goal: bool
    success_distance: float = SUCCESS_DISTANCE
    variant: str = "paper"

    @classmethod
    def paper(cls, task: TaskSpec, eps: float = PAPER_COST_EPS) -> CostBox:
        """The paper's box: obstacle + object half-extents + eps on each tested axis, goal-free.

        Args:
            task: The task whose obstacle and object sizes to use.
            eps: The margin (0.05 in the paper's experiments).
        """
        half = tuple(float(o + b + eps) for o, b in zip(task.obstacle_half, task.object_half, strict=True))
        return cls(half_width=half, axes=task.cost_axes, exclude_at_goal=False, variant="paper")  # type: ignore[arg-type]

    @classmethod
    def release(cls, task: TaskSpec) -> CostBox:
        """The release's box: (obstacle + object half-extents) / 2 + the task's margin.

        The release adds ``geom_size / 2`` although MuJoCo's geom size already is a
        half-extent, so its box reaches only a quarter of the obstacle's edge past the centre;
        its margins are per task and only Reach and PickAndPlace ignore points at the goal.
        """
        half = tuple(
            float((o + b) / 2 + task.release_cost_eps)
            for o, b in zip(task.obstacle_half, task.object_half, strict=True)
        )
        return cls(
            half_width=half,  # type: ignore[arg-type]
            axes=task.cost_axes,
            exclude_at_goal=task.release_excludes_at_goal,
            variant="release",
        )

    @classmethod
    def for_task(cls, task: TaskSpec, variant: str = "paper") -> CostBox:
        """The named variant's box for a task (``"paper"`` or ``"release"``)."""
        if variant == "paper":
            return cls.paper(task)
        if variant == "release":
            return cls.release(task)
        from rbsl_lab.errors import InvalidOptionError

        raise InvalidOptionError(f"unknown cost box {variant!r}; valid: {', '.join(COST_VARIANTS)}")


def inside_box(point: ArrayLike, obstacle: ArrayLike, box: CostBox) -> NDArray[np.bool_]:
    """Whether points lie inside the cost box (boundary included), ignoring the goal rule.

    Args:
        point: Tested points ``(..., 3)``.
        obstacle: Obstacle centres ``(..., 3)``, broadcastable against ``point``.
        box: The cost box.

    Returns:
        Boolean array ``(...)``: ``|p_i - o_i| <= L_i + eps`` on every tested axis.
    """
    d = np.abs(np.asarray(point, dtype=np.float64) - np.asarray(obstacle, dtype=np.float64))
    within = d <= np.asarray(box.half_width, dtype=np.float64)
    within = within | ~np.asarray(box.axes, dtype=bool)
    inside: NDArray[np.bool_] = np.all(within, axis=-1)
    return inside


def compute_cost(
    point: ArrayLike,
    obstacle: ArrayLike,
    goal: ArrayLike | None,
    box: CostBox,
) -> NDArray[np.float32]:
    """The per-step safety cost c(s) of the paper's section V-A, vectorised.

    Args:
        point: Tested points ``(..., 3)``: the grip site for Reach, the object for the
            other tasks (in every task this is the achieved goal).
        obstacle: Obstacle centres ``(..., 3)`` (``obs[..., task.obstacle_slice]``).
        goal: Desired goals ``(..., 3)``; needed only when ``box.exclude_at_goal`` (the release's
            box on Reach and PickAndPlace), else ignored and may be ``None``.
        box: The cost box (``CostBox.paper(task)`` or ``CostBox.release(task)``).

    Returns:
        Costs ``(...)`` as float32, each 0.0 or 1.0.

    Raises:
        ValueError: if the last axis is not of size 3, or the goal is missing when needed.
    """
    p = np.asarray(point, dtype=np.float64)
    o = np.asarray(obstacle, dtype=np.float64)
    if p.shape[-1:] != (3,) or o.shape[-1:] != (3,):
        raise ValueError(f"positions must end in an axis of size 3, got {p.shape} and {o.shape}")
    cost = inside_box(p, o, box)
    if box.exclude_at_goal:
        if goal is None:
            raise ValueError("this cost box ignores points at the goal, so a goal is required")
        g = np.asarray(goal, dtype=np.float64)
        at_goal = np.linalg.norm(p - g, axis=-1) < box.success_distance
        cost = cost & ~at_goal
    return cost.astype(np.float32)
