"""Shared planning for the scripted experts: the hand model, paths around the box, the base controller."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from itertools import pairwise
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rbsl_lab.envs.tasks import TaskSpec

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


#: Table tops (x-y rectangle, before the far-side growth) of the stock Fetch scenes and the Panda's.
_TABLE_XY = {
    "reach": ((1.05, 0.40), (1.55, 1.10)),
    "push": ((1.05, 0.40), (1.55, 1.10)),
    "pickandplace": ((1.05, 0.40), (1.55, 1.10)),
    "slide": ((0.699, 0.300), (1.949, 1.200)),
    # the Panda: its table (x -0.85..0.25) cut to where the hand reaches pointing down
    "panda_push": ((-0.28, -0.35), (0.22, 0.35)),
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
