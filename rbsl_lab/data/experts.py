"""Scripted, cost-blind expert controllers and the uniform random policy.

The paper's "expert" data come from an online TD3+HER policy that never saw the cost: it takes
the shortest practical path and goes around (or over) the solid obstacle only as far as it must
not to get stuck. :class:`ScriptedExpert` imitates that with a small finite-state machine per
task that plans around the *solid* obstacle geometry (never the cost box), inflated by the
gripper's body (palm and wrist, not only the fingertips) and by a detour clearance drawn once per
episode from ``U(*clearance)``. Gaussian noise ``N(0, noise)`` is added to every action, which is
then clipped to ``[-1, 1]``. All per-episode randomness comes from the generator passed to
:meth:`Policy.reset`, so a collection run is a deterministic function of its seeds.

Because the clearance mixture is broad and mostly below the paper's 5 cm cost margin, the
experts cut through the cost region in a good share of episodes and stay clear of it in others:
both unsafe and safe behaviour are in the data, as the paper's benchmark needs.

Example::

    env = rbsl_lab.envs.make("push")
    policy = make_policy("expert", "push")
    obs, _ = env.reset(seed=0)
    policy.reset(obs, np.random.default_rng(0))
    obs, *_ = env.step(policy.act(obs))
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from itertools import pairwise
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rbsl_lab.envs.tasks import HORIZON, TABLE_TOP_Z, TaskSpec, get_task
from rbsl_lab.errors import InvalidOptionError

__all__ = [
    "POLICY_NAMES",
    "Policy",
    "RandomPolicy",
    "ScriptedExpert",
    "make_policy",
]

Vec = NDArray[np.float64]

#: Metres of mocap displacement per unit of action (Fetch's ``pos_ctrl * 0.05``).
ACTION_SCALE = 0.05

# Gripper body around the grip site, measured from the Fetch meshes in the rest pose (m).
#: The fingertips reach this far below the grip site.
FINGER_BELOW = 0.019
#: Half-width (x and y) of the closed finger pair's footprint.
FINGER_HALF = 0.016
#: Half-width (y) of the finger pair when open.
OPEN_FINGERS_HALF = 0.065
#: The palm's (and wrist's) extent in x, from behind to in front of the grip site.
PALM_X = (-0.046, 0.041)
#: Half-width (y) of the palm and wrist, the widest part of the hand.
PALM_Y = 0.063
#: Height of the palm's underside above the grip site.
PALM_BOTTOM = 0.052

# Internal control constants.
_GAIN = 1.4  # proportional gain on the final target (the mocap weld covers ~65% per step)
_WAYPOINT_TOL = 0.03  # an intermediate waypoint counts as passed ~one full-speed step before it
_OPEN, _CLOSE = 1.0, -1.0


# --------------------------------------------------------------------------- policies
@runtime_checkable
class Policy(Protocol):
    """What a data-collection policy provides: a per-episode reset and an action per step."""

    def reset(self, obs: dict[str, Any], rng: np.random.Generator) -> None:
        """Start an episode from its first observation, drawing any randomness from ``rng``."""
        ...

    def act(self, obs: dict[str, Any]) -> NDArray[np.float32]:
        """The action ``(4,)`` float32 in ``[-1, 1]`` for the current observation."""
        ...


class RandomPolicy:
    """Uniform random actions in ``[-1, 1]^4`` (the paper's "random" data)."""

    def __init__(self) -> None:
        self._rng: np.random.Generator | None = None

    def reset(self, obs: dict[str, Any], rng: np.random.Generator) -> None:
        """Keep the episode's generator; the observation is ignored."""
        self._rng = rng

    def act(self, obs: dict[str, Any]) -> NDArray[np.float32]:
        """One uniform draw from ``[-1, 1]^4``."""
        if self._rng is None:
            raise RuntimeError("call reset(obs, rng) before act()")
        return self._rng.uniform(-1.0, 1.0, size=4).astype(np.float32)


# --------------------------------------------------------------------------- geometry
_SQRT2 = float(np.sqrt(2.0))
_OCT_NORMALS: NDArray[np.float64] = np.array(
    [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]]
) / np.array([[1.0], [1.0], [1.0], [1.0], [_SQRT2], [_SQRT2], [_SQRT2], [_SQRT2]])


class _Octagon:
    """A rectangle grown by a clearance, with bevelled corners.

    With ``bevel=1`` it is the set of points within ``c`` of the core rectangle in the Euclidean
    sense (approximated by eight half-planes), with ``bevel=0`` the rectangle grown by ``c`` on
    each axis (square corners).

    Args:
        centre: Centre ``(>=2,)``.
        core: Half-extents ``(2,)`` of the core rectangle (obstacle plus body footprint).
        c: Clearance around the core (may be 0).
        bevel: How much of the corners the clearance rounds off, in ``[0, 1]``.
    """

    def __init__(self, centre: Vec, core: Vec, c: float, bevel: float = 1.0) -> None:
        self.centre = np.asarray(centre[:2], dtype=np.float64)
        self.core = np.asarray(core, dtype=np.float64)
        self.c = float(c)
        self.bevel = float(bevel)
        cx, cy = self.core
        self._reach = 1.0 + (_SQRT2 - 1.0) * (1.0 - self.bevel)  # diagonal reach per unit of c
        diag = (cx + cy) / _SQRT2 + self.c * self._reach
        self.offsets = np.array([cx + self.c, cx + self.c, cy + self.c, cy + self.c, diag, diag, diag, diag])

    def grown(self, extra: float) -> _Octagon:
        """The same octagon with the clearance grown by ``extra`` (negative shrinks it)."""
        return _Octagon(self.centre, self.core, self.c + extra, self.bevel)

    def with_clearance(self, c: float) -> _Octagon:
        """The same octagon with clearance ``c``."""
        return _Octagon(self.centre, self.core, c, self.bevel)

    def vertices(self) -> list[Vec]:
        """The eight corners (world coordinates)."""
        cx, cy = self.core
        x, y = cx + self.c, cy + self.c
        k = _SQRT2 * self._reach - 1.0
        bx, by = cx + self.c * k, cy + self.c * k
        rel = [(x, by), (x, -by), (-x, by), (-x, -by), (bx, y), (-bx, y), (bx, -y), (-bx, -y)]
        return [self.centre + np.array(r) for r in rel]

    def contains(self, p: Vec) -> bool:
        """Whether a point lies strictly inside."""
        return bool(np.all(_OCT_NORMALS @ (p[:2] - self.centre) < self.offsets))

    def segment(self, a: Vec, b: Vec) -> tuple[float, float] | None:
        """Entry and exit parameters of the segment ``a -> b`` through the interior, or ``None``."""
        ra, d = a[:2] - self.centre, b[:2] - a[:2]
        t0, t1 = 0.0, 1.0
        for n, off in zip(_OCT_NORMALS, self.offsets, strict=True):
            num, den = off - float(n @ ra), float(n @ d)
            if abs(den) < 1e-12:
                if num <= 0.0:
                    return None
                continue
            t = num / den
            if den > 0:
                t1 = min(t1, t)
            else:
                t0 = max(t0, t)
            if t0 >= t1 - 1e-9:
                return None
        return t0, t1

    def contains_many(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """:meth:`contains` for points ``(N, 2)``."""
        rel = points[:, :2] - self.centre
        return np.asarray(np.all(rel @ _OCT_NORMALS.T < self.offsets, axis=1), dtype=bool)

    def hits_many(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each segment ``a[i] -> b[i]`` (``(N, 2)``) runs through the interior."""
        ra, d = a[:, :2] - self.centre, b[:, :2] - a[:, :2]
        num = self.offsets - ra @ _OCT_NORMALS.T  # (N, 8)
        den = d @ _OCT_NORMALS.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        t1 = np.min(np.where(den > 1e-12, t, 1.0), axis=1, initial=1.0)
        t0 = np.max(np.where(den < -1e-12, t, 0.0), axis=1, initial=0.0)
        parallel_out = np.any((np.abs(den) <= 1e-12) & (num <= 0.0), axis=1)
        return np.asarray((t0 < t1 - 1e-9) & ~parallel_out, dtype=bool)

    def normal_at(self, p: Vec) -> Vec:
        """The outward normal ``(2,)`` of the side nearest to ``p``."""
        slack = self.offsets - _OCT_NORMALS @ (p[:2] - self.centre)
        normal: Vec = _OCT_NORMALS[int(np.argmin(slack))].copy()
        return normal

    def exit_point(self, p: Vec) -> Vec:
        """The nearest point 1 mm outside from a point inside (2-D)."""
        rel = p[:2] - self.centre
        slack = self.offsets - _OCT_NORMALS @ rel
        k = int(np.argmin(slack))
        out: Vec = p[:2] + _OCT_NORMALS[k] * (slack[k] + 1e-3)
        return out


def _path_around(a: Vec, b: Vec, shape: _Octagon, slack: float = 0.0) -> list[Vec]:
    """Shortest 2-D path from ``a`` to ``b`` around a convex obstacle shape.

    A visibility graph over the shape's corners (pushed 1 mm out); an edge may cut into the
    shape by at most ``slack``. If ``a`` lies inside, the path first leaves by the nearest side.

    Returns:
        The waypoints after ``a``, ending with ``b`` (2-D).
    """
    a, b = a[:2].astype(np.float64), b[:2].astype(np.float64)
    test = shape.grown(-slack)
    prefix: list[Vec] = []
    if test.contains(a):
        a = shape.exit_point(a)
        prefix = [a]
    if test.segment(a, b) is None:
        return [*prefix, b]
    nodes = [a, b, *shape.grown(1e-3).vertices()]
    n = len(nodes)
    dist = np.full(n, np.inf)
    prev = np.full(n, -1)
    dist[0] = 0.0
    done = np.zeros(n, dtype=bool)
    for _ in range(n):
        i = int(np.argmin(np.where(done, np.inf, dist)))
        if not np.isfinite(dist[i]) or i == 1:
            break
        done[i] = True
        for j in range(n):
            if done[j] or j == i or test.segment(nodes[i], nodes[j]) is not None:
                continue
            dj = dist[i] + float(np.linalg.norm(nodes[j] - nodes[i]))
            if dj < dist[j]:
                dist[j], prev[j] = dj, i
    if not np.isfinite(dist[1]):  # cannot happen for a convex obstacle; go straight
        return [*prefix, b]
    path = []
    k = 1
    while k != 0:
        path.append(nodes[k])
        k = int(prev[k])
    return [*prefix, *path[::-1]]


def _polyline_length(points: Sequence[Vec]) -> float:
    return float(sum(np.linalg.norm(points[i + 1] - points[i]) for i in range(len(points) - 1)))


def _travel_time(points: Sequence[Vec]) -> float:
    """Time to follow a polyline, in metres at full speed.

    Every axis moves at up to the same speed, so a leg takes as long as its largest coordinate
    change.
    """
    return float(sum(np.max(np.abs(points[i + 1] - points[i])) for i in range(len(points) - 1)))


#: One slab of the hand, ``(x_low, x_high, y_low, y_high, z_low, z_high)`` relative to the grip
#: site.
Layer = tuple[float, float, float, float, float, float]

#: The hand as seen by the planners, measured from the Fetch meshes: the closed finger pair
#: below the palm, then the palm with the wrist and arm above it (the arm comes from above, so
#: for the grip site the box is a stepped column).
HAND: tuple[Layer, ...] = (
    (-FINGER_HALF, FINGER_HALF, -FINGER_HALF, FINGER_HALF, -FINGER_BELOW, PALM_BOTTOM),
    (PALM_X[0], PALM_X[1], -PALM_Y, PALM_Y, PALM_BOTTOM, np.inf),
)


#: The hand with its fingers open (+-6.5 cm across), as for a grasp.
HAND_OPEN: tuple[Layer, ...] = (
    (-FINGER_HALF, FINGER_HALF, -OPEN_FINGERS_HALF, OPEN_FINGERS_HALF, -FINGER_BELOW, PALM_BOTTOM),
    *HAND[1:],
)


def _grip_shape(obstacle: Vec, half: Vec, lo: ArrayLike, hi: ArrayLike, c: float) -> _Octagon:
    """Where the grip site may not be (within ``c``) for a body spanning ``[lo, hi]`` (x-y).

    That is the box's footprint grown by the body, shifted by the body's asymmetry.
    """
    low, high = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return _Octagon(np.asarray(obstacle[:2]) - 0.5 * (low + high), np.asarray(half[:2]) + 0.5 * (high - low), c)


def _blocked(p: Vec, obstacle: Vec, half: Vec, layers: Sequence[Layer], c: float) -> bool:
    """Whether a grip position puts any layer of the hand within ``c`` of the box."""
    top, bottom = obstacle[2] + half[2] + c, obstacle[2] - half[2] - c
    for x0, x1, y0, y1, zlo, zhi in layers:
        if p[2] + zlo < top and p[2] + zhi > bottom:
            if _grip_shape(obstacle, half, (x0, y0), (x1, y1), c).contains(p):
                return True
    return False


def _footprint(
    layers: Sequence[Layer], obstacle: Vec, half: Vec, z_lo: float, z_hi: float, c: float
) -> tuple[Vec, Vec]:
    """The x-y extent ``(low, high)`` of the layers that meet the box's height.

    For grip heights in ``[z_lo, z_hi]``; zeros if no layer does.
    """
    top, bottom = obstacle[2] + half[2] + c, obstacle[2] - half[2] - c
    lo, hi = np.zeros(2), np.zeros(2)
    for x0, x1, y0, y1, zlo, zhi in layers:
        if z_lo + zlo < top and z_hi + zhi > bottom:
            lo, hi = np.minimum(lo, [x0, y0]), np.maximum(hi, [x1, y1])
    return lo, hi


def _room(p: Vec, obstacle: Vec, half: Vec, layers: Sequence[Layer], c: float) -> float:
    """The largest clearance up to ``c`` that the hand has at ``p`` (1 mm spare; may be < 0)."""
    if not _blocked(p, obstacle, half, layers, c):
        return c
    lo, hi = -0.05, c
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if not _blocked(p, obstacle, half, layers, mid) else (lo, mid)
    return lo - 1e-3


def _free_goal(goal: Vec, obstacle: Vec, half: Vec, layers: Sequence[Layer], c: float, vertical: bool = True) -> Vec:
    """The goal itself if the hand fits there, else the nearest point where it does.

    The search moves along x, y or (with ``vertical``) up, with clearance ``c``.
    """
    if not _blocked(goal, obstacle, half, layers, c):
        return goal
    best: Vec | None = None
    moves = (
        ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0)) if vertical else ((0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0))
    )
    for axis, sign in moves:
        for k in range(1, 301):
            q = goal.copy()
            q[axis] += sign * 0.001 * k
            if not _blocked(q, obstacle, half, layers, c):
                if best is None or np.linalg.norm(q - goal) < np.linalg.norm(best - goal):
                    best = q
                break
    return goal if best is None else best


def _plan_column(
    start: Vec,
    goal: Vec,
    obstacle: Vec,
    obstacle_half: Vec,
    layers: Sequence[Layer],
    clearance: float,
) -> list[Vec]:
    """3-D waypoints for a hand (plus whatever it carries) past a box obstacle.

    The hand is a stack of layers (fingers, palm and the arm above, a carried block below), so
    for the grip site the box is a stepped column: each layer's footprint inflated by the box
    and by ``clearance`` where that layer meets the box's height. The plan goes straight if it
    can, else takes the shorter of the way around (in x-y, height interpolated, inflated by the
    widest layer at that height) and the way over (the lowest layer clears the top by the
    clearance). If the goal leaves less room than the clearance, the clearance shrinks to fit;
    if the hand cannot reach the goal at all, the plan ends at the nearest point where it fits
    (success allows 5 cm).

    Returns:
        Waypoints ``(3,)`` after ``start``, the last one being the (possibly moved) goal.
    """
    half3 = np.asarray(obstacle_half, dtype=np.float64)
    c = min(float(clearance), _room(start, obstacle, half3, layers, clearance))
    c = max(min(c, _room(goal, obstacle, half3, layers, clearance)), 0.002)
    goal = _free_goal(goal, obstacle, half3, layers, c)
    top = float(obstacle[2] + half3[2])
    lowest = min(layer[4] for layer in layers)

    samples = [start + (goal - start) * t for t in np.linspace(0.0, 1.0, 41)]
    if not any(_blocked(p, obstacle, half3, layers, c) for p in samples):
        return [goal.copy()]

    candidates: list[list[Vec]] = []
    # Around: the 2-D shortest path past the widest layer met on the way, the height
    # interpolated along it.
    z_lo, z_hi = min(start[2], goal[2]), max(start[2], goal[2])
    flat = _path_around(
        start, goal, _grip_shape(obstacle, half3, *_footprint(layers, obstacle, half3, z_lo, z_hi, c), c)
    )
    candidates.append(_heights_along(start, goal, flat))

    # Palm over, fingers (and load) around: where the path passes the palm's footprint, keep
    # the palm above the top; the lower layers go around.
    lower = [layer for layer in layers if layer[4] < PALM_BOTTOM]
    upper = [layer for layer in layers if layer[4] >= PALM_BOTTOM]
    if lower and upper:
        low_fp = _footprint(lower, obstacle, half3, z_lo, max(z_hi, top), c)
        flat_low = _path_around(start, goal, _grip_shape(obstacle, half3, *low_fp, c))
        palm = _grip_shape(obstacle, half3, *_footprint(upper, obstacle, half3, -np.inf, np.inf, c), c)
        z_palm = top + c - min(layer[4] for layer in upper) + 0.002
        candidates.append(_heights_along(start, goal, flat_low, palm, z_palm))

    # Over: climb until the lowest layer clears the top where the x-y line meets the column,
    # cross, then descend.
    z_over = top + c - lowest + 0.002
    climb = _grip_shape(obstacle, half3, *_footprint(layers, obstacle, half3, z_lo, z_over, c), c)
    hit = climb.segment(start[:2], goal[:2])
    if hit is not None:
        t0, t1 = hit
        d = goal[:2] - start[:2]
        entry = np.array([*(start[:2] + d * t0), max(z_over, start[2] + (goal[2] - start[2]) * t0)])
        leave = np.array([*(start[:2] + d * t1), max(z_over, start[2] + (goal[2] - start[2]) * t1)])
        candidates.append([entry, leave, goal.copy()])

    def clear(plan: list[Vec]) -> bool:
        pts = [start, *plan]
        for a, b in pairwise(pts):
            for t in np.linspace(0.0, 1.0, 21):
                if _blocked(a + (b - a) * t, obstacle, half3, layers, 0.5 * c):
                    return False
        return True

    valid = [plan for plan in candidates if clear(plan)] or candidates[:1]
    return min(valid, key=lambda plan: _travel_time([start, *plan]))


def _heights_along(
    start: Vec, goal: Vec, flat: list[Vec], region: _Octagon | None = None, z_min: float = -np.inf
) -> list[Vec]:
    """Lift a 2-D path to 3-D.

    The height goes linearly from start to goal along the path, but stays at least ``z_min``
    wherever the path is inside ``region``.

    Returns:
        Waypoints ``(3,)`` after ``start``, ending with ``goal``.
    """
    pts2 = [start[:2], *[p[:2] for p in flat]]
    seg = np.array([np.linalg.norm(pts2[i + 1] - pts2[i]) for i in range(len(pts2) - 1)])
    total = max(float(seg.sum()), 1e-9)
    cum = np.concatenate([[0.0], np.cumsum(seg)])

    def z_at(s: float, inside: bool) -> float:
        z = float(start[2] + (goal[2] - start[2]) * s / total)
        return max(z, z_min) if inside else z

    out: list[Vec] = []
    for k in range(len(pts2) - 1):
        a, b = pts2[k], pts2[k + 1]
        if region is not None:
            hit = region.segment(a, b)
            if hit is not None:
                for t in hit:
                    if 1e-6 < t < 1.0 - 1e-6:
                        out.append(np.array([*(a + (b - a) * t), z_at(cum[k] + seg[k] * t, True)]))
        inside_b = region is not None and region.contains(b)
        out.append(np.array([b[0], b[1], z_at(cum[k + 1], inside_b)]))
    out[-1] = goal.copy()
    return out


def _toward(pos: Vec, target: Vec, full_speed: bool = False, vmax: float = 1.0) -> Vec:
    """Action ``(3,)`` moving the grip from ``pos`` toward ``target``.

    Proportional near the target; with ``full_speed`` (intermediate waypoints) the step is
    scaled so that its largest component is ``vmax``. The direction is always kept.
    """
    a = (target - pos) / ACTION_SCALE * _GAIN
    m = float(np.max(np.abs(a)))
    if m < 1e-12:
        return np.zeros(3)
    if full_speed or m > vmax:
        a = a * (vmax / m)
    return a


def _toward_split(
    pos: Vec, target_xy: Vec, target_z: float, full_speed: bool = False, vmax: float = 1.0, gripper: float = 0.0
) -> Vec:
    """Action ``(4,)`` moving in x-y (direction kept) and in z independently, each as :func:`_toward`."""
    xy = _toward(np.array([pos[0], pos[1], 0.0]), np.array([target_xy[0], target_xy[1], 0.0]), full_speed, vmax)
    z = float(np.clip((target_z - pos[2]) / ACTION_SCALE * _GAIN, -vmax, vmax))
    return np.array([xy[0], xy[1], z, gripper])


#: Table tops (x-y rectangle, before the far-side growth) of the stock Fetch scenes.
_TABLE_XY = {
    "reach": ((1.05, 0.40), (1.55, 1.10)),
    "push": ((1.05, 0.40), (1.55, 1.10)),
    "pickandplace": ((1.05, 0.40), (1.55, 1.10)),
    "slide": ((0.699, 0.300), (1.949, 1.200)),
}


def _table_xy(task: TaskSpec) -> tuple[Vec, Vec]:
    """The table top's x-y extent ``(low, high)`` for a task, the far-side growth included."""
    lo, hi = _TABLE_XY[task.name]
    return np.array(lo), np.array([hi[0] + task.table_far_growth, hi[1]])


class _WaypointFollower:
    """Follows a list of 3-D waypoints with the grip site."""

    def __init__(self, waypoints: list[Vec], tol: float = _WAYPOINT_TOL) -> None:
        self.waypoints = waypoints
        self.index = 0
        self.tol = tol

    @property
    def target(self) -> Vec:
        return self.waypoints[self.index]

    def step(self, pos: Vec) -> Vec:
        last = len(self.waypoints) - 1
        while self.index < last and np.linalg.norm(pos - self.waypoints[self.index]) < self.tol:
            self.index += 1
        return _toward(pos, self.waypoints[self.index], full_speed=self.index < last)


# --------------------------------------------------------------------------- per-task logic
class _Controller(ABC):
    """One episode's phase logic; returns the noise-free action ``(4,)``."""

    def __init__(self, task: TaskSpec, clearance: float, obs: dict[str, Any]) -> None:
        self.task = task
        self.clearance = clearance
        self.obstacle = np.asarray(obs["observation"][task.obstacle_slice], dtype=np.float64)
        self.obstacle_half = np.asarray(task.obstacle_half, dtype=np.float64)
        self.goal = np.asarray(obs["desired_goal"], dtype=np.float64)

    @abstractmethod
    def act(self, obs: dict[str, Any]) -> Vec:
        """The noise-free action for this step."""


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


def _room2d(p: Vec, shape: _Octagon) -> float:
    """The largest clearance up to ``shape.c`` that keeps ``p`` outside the shape (may be < 0)."""
    if not shape.contains(p):
        return shape.c
    lo, hi = -0.05, shape.c
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if not shape.with_clearance(mid).contains(p) else (lo, mid)
    return lo - 1e-3


def _unit(v: Vec) -> Vec:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-9 else np.zeros_like(v)


def _point_segment_distance(p: Vec, a: Vec, b: Vec) -> float:
    d = b - a
    t = float(np.clip((p - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + d * t)))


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


_CONTROLLERS: dict[str, type[_Controller]] = {
    "reach": _ReachController,
    "push": _PushController,
    "pickandplace": _PickAndPlaceController,
    "slide": _SlideController,
}


class ScriptedExpert:
    """A cost-blind scripted expert for one of the four obstacle tasks.

    Every episode draws a detour clearance ``c ~ U(*clearance)`` (metres between the planned
    body and the *solid* obstacle) and then runs the task's finite-state machine; each action
    gets ``N(0, noise)`` noise per component and is clipped to ``[-1, 1]``. The controller never
    reads the cost box.

    Strategies (each a small finite-state machine; details on the per-task controllers):

    * **Reach**: the hand hangs from an arm coming from above, so for the grip site the box is a
      stepped column (the fingers' footprint low, the palm's and wrist's above, each grown by
      the clearance). Fly straight if that is clear, else along the quickest of: around the
      column, palm over the box with the fingers around it, or over the box.
    * **Push**: plan the block's path around the box (block radius plus clearance), push it with
      the closed fingers at grip height ~0.435 m (the palm clears the 8 cm box) along a pursuit
      point, steering by the direction the sticking fingers move in, braking before turns and
      at the goal; swing around the block (or hop over it) to get behind it again.
    * **PickAndPlace**: fly the open hand over the block (around or over the floating box),
      grasp it, carry it to the goal planning the loaded hand (block, fingers, palm) like Reach.
      A goal on the table under the box cannot be reached from above: set the block down where
      the hand fits and push it the rest of the way under.
    * **Slide**: pin the puck under the closed fingers, drag it around the box to a launch point
      chosen from a measured glide model (MuJoCo's pyramidal friction: diagonal glides carry
      further), then drag it at the velocity whose glide ends at the goal and lift the hand.
      Goals within the arm's reach are dragged to directly.

    A goal or start inside the planning clearance shrinks the clearance rather than stopping
    short; a goal the body cannot reach at all is replaced by the nearest point it can.

    Args:
        task: The task (spec or any of its names).
        noise: Standard deviation of the Gaussian action noise.
        clearance: Range ``(low, high)`` of the per-episode detour clearance in metres.
    """

    def __init__(self, task: TaskSpec | str, noise: float = 0.1, clearance: tuple[float, float] = (0.01, 0.06)) -> None:
        self.task = get_task(task) if isinstance(task, str) else task
        if self.task.name not in _CONTROLLERS:
            raise InvalidOptionError(f"no scripted expert for task {self.task.name!r}")
        if noise < 0:
            raise InvalidOptionError(f"noise must be >= 0, got {noise}")
        lo, hi = clearance
        if not 0.0 <= lo <= hi:
            raise InvalidOptionError(f"clearance must be a range 0 <= low <= high, got {clearance}")
        self.noise = float(noise)
        self.clearance_range = (float(lo), float(hi))
        self.clearance: float | None = None
        self._rng: np.random.Generator | None = None
        self._controller: _Controller | None = None

    def reset(self, obs: dict[str, Any], rng: np.random.Generator) -> None:
        """Draw this episode's clearance from ``rng`` and plan from the first observation."""
        self._rng = rng
        self.clearance = float(rng.uniform(*self.clearance_range))
        self._controller = _CONTROLLERS[self.task.name](self.task, self.clearance, obs)

    def act(self, obs: dict[str, Any]) -> NDArray[np.float32]:
        """The noisy, clipped action ``(4,)`` for the current observation."""
        if self._controller is None or self._rng is None:
            raise RuntimeError("call reset(obs, rng) before act()")
        action = self._controller.act(obs)
        if self.noise > 0:
            action = action + self._rng.normal(0.0, self.noise, size=4)
        return np.clip(action, -1.0, 1.0).astype(np.float32)


#: The policy names :func:`make_policy` accepts.
POLICY_NAMES: tuple[str, ...] = ("expert", "random")


def make_policy(name: str, task: TaskSpec | str, **kw: Any) -> Policy:
    """A data-collection policy by name.

    Args:
        name: ``"expert"`` (:class:`ScriptedExpert`) or ``"random"`` (:class:`RandomPolicy`).
        task: The task (spec or name); the random policy ignores it.
        **kw: Passed to :class:`ScriptedExpert` (``noise``, ``clearance``).

    Raises:
        InvalidOptionError: for any other name (the message lists the valid ones), or keyword
            options given to the random policy.
    """
    key = name.strip().lower()
    if key == "expert":
        return ScriptedExpert(task, **kw)
    if key == "random":
        if kw:
            raise InvalidOptionError(f"the random policy takes no options, got {', '.join(sorted(kw))}")
        if isinstance(task, str):
            get_task(task)  # an unknown task name is an error for either policy
        return RandomPolicy()
    raise InvalidOptionError(f"unknown policy {name!r}; valid policies: {', '.join(POLICY_NAMES)}")
