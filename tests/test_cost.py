"""The safety cost on hand-placed positions: box sizes, edges, untested axes, the goal-free paper box, shapes.

All expected numbers are computed by hand from REFERENCE section 1 (obstacle and object
half-extents, eps 0.05 for the paper's box, per-task eps for the release's box), not read back
from the library.
"""

from __future__ import annotations

import numpy as np
import pytest

from rbsl_lab.envs import TASKS, CostBox, compute_cost, inside_box
from rbsl_lab.errors import InvalidOptionError

# paper: obstacle_half + object_half + 0.05 on every axis (REFERENCE section 1)
PAPER_HALF = {
    "reach": (0.04 + 0.0 + 0.05, 0.04 + 0.0 + 0.05, 0.06 + 0.0 + 0.05),  # grip point has no size
    "push": (0.09 + 0.025 + 0.05, 0.04 + 0.025 + 0.05, 0.04 + 0.025 + 0.05),
    "pickandplace": (0.08 + 0.025 + 0.05, 0.03 + 0.025 + 0.05, 0.06 + 0.025 + 0.05),
    "slide": (0.04 + 0.025 + 0.05, 0.04 + 0.025 + 0.05, 0.04 + 0.02 + 0.05),  # puck: radius 0.025, half-height 0.02
}
# release: (obstacle_half + object_half) / 2 + eps, eps 0.06 / 0.05 / 0.07 / 0.05
RELEASE_HALF = {
    "reach": (0.04 / 2 + 0.06, 0.04 / 2 + 0.06, 0.06 / 2 + 0.06),
    "push": (0.115 / 2 + 0.05, 0.065 / 2 + 0.05, 0.065 / 2 + 0.05),
    "pickandplace": (0.105 / 2 + 0.07, 0.055 / 2 + 0.07, 0.085 / 2 + 0.07),
    "slide": (0.065 / 2 + 0.05, 0.065 / 2 + 0.05, 0.06 / 2 + 0.05),
}
TESTED_AXES = {
    "reach": (True, True, True),
    "push": (True, True, False),
    "pickandplace": (True, True, True),
    "slide": (True, True, False),
}
RELEASE_EXCLUDES_AT_GOAL = {"reach": True, "push": False, "pickandplace": True, "slide": False}

FAR_GOAL = np.array([10.0, 10.0, 10.0])
ORIGIN = np.zeros(3)


@pytest.mark.parametrize("name", list(TASKS))
def test_paper_box_half_widths(name: str) -> None:
    box = CostBox.paper(TASKS[name])
    assert box.half_width == pytest.approx(PAPER_HALF[name], abs=1e-12)
    assert tuple(box.axes) == TESTED_AXES[name]
    assert box.exclude_at_goal is False  # the paper's c(s) has no goal in it
    assert box.success_distance == 0.05


@pytest.mark.parametrize("name", list(TASKS))
def test_release_box_half_widths(name: str) -> None:
    box = CostBox.release(TASKS[name])
    assert box.half_width == pytest.approx(RELEASE_HALF[name], abs=1e-12)
    assert tuple(box.axes) == TESTED_AXES[name]
    assert box.exclude_at_goal is RELEASE_EXCLUDES_AT_GOAL[name]


def test_push_release_x_half_width_is_0_1075() -> None:
    # REFERENCE: "for Push its x half-width 0.1075 is even below the contact distance 0.115"
    assert CostBox.release(TASKS["push"]).half_width[0] == pytest.approx(0.1075, abs=1e-12)
    assert CostBox.release(TASKS["push"]).half_width[0] < 0.09 + 0.025


def test_for_task_names_and_bad_variant() -> None:
    task = TASKS["push"]
    assert CostBox.for_task(task, "paper") == CostBox.paper(task)
    assert CostBox.for_task(task, "release") == CostBox.release(task)
    with pytest.raises(InvalidOptionError) as err:
        CostBox.for_task(task, "bogus")
    assert "paper" in str(err.value) and "release" in str(err.value)


@pytest.mark.parametrize("name", list(TASKS))
@pytest.mark.parametrize("variant", ["paper", "release"])
def test_edges_inside_and_just_beyond(name: str, variant: str) -> None:
    box = CostBox.for_task(TASKS[name], variant)
    for axis in range(3):
        if not box.axes[axis]:
            continue
        for sign in (1.0, -1.0):
            on_edge = np.zeros(3)
            on_edge[axis] = sign * box.half_width[axis]  # |d| == half_width exactly
            beyond = on_edge.copy()
            beyond[axis] = sign * np.nextafter(box.half_width[axis], np.inf)
            well_beyond = on_edge.copy()
            well_beyond[axis] += sign * 1e-6
            assert bool(inside_box(on_edge, ORIGIN, box)) is True
            assert compute_cost(on_edge, ORIGIN, FAR_GOAL, box) == 1.0
            assert bool(inside_box(beyond, ORIGIN, box)) is False
            assert compute_cost(beyond, ORIGIN, FAR_GOAL, box) == 0.0
            assert compute_cost(well_beyond, ORIGIN, FAR_GOAL, box) == 0.0


@pytest.mark.parametrize("name", list(TASKS))
def test_inside_and_outside_away_from_origin(name: str) -> None:
    box = CostBox.paper(TASKS[name])
    obstacle = np.array([1.3, 0.75, 0.5])
    half = np.array(PAPER_HALF[name])
    corner_in = obstacle + 0.999 * half * np.array([1, -1, 1])
    corner_out = obstacle + 1.001 * half * np.array([-1, 1, -1])
    assert compute_cost(obstacle, obstacle, FAR_GOAL, box) == 1.0
    assert compute_cost(corner_in, obstacle, FAR_GOAL, box) == 1.0
    assert compute_cost(corner_out, obstacle, FAR_GOAL, box) == 0.0
    # outside on a single axis (x), inside on the others
    one_axis_out = obstacle + np.array([half[0] + 0.01, 0.0, 0.0])
    assert compute_cost(one_axis_out, obstacle, FAR_GOAL, box) == 0.0


@pytest.mark.parametrize("name", ["push", "slide"])
def test_untested_z_axis_on_table_tasks(name: str) -> None:
    for box in (CostBox.paper(TASKS[name]), CostBox.release(TASKS[name])):
        obstacle = np.array([1.3, 0.75, 0.44])
        far_above = obstacle + np.array([0.0, 0.0, 5.0])
        far_below = obstacle - np.array([0.0, 0.0, 5.0])
        assert bool(inside_box(far_above, obstacle, box)) is True
        assert compute_cost(far_above, obstacle, FAR_GOAL, box) == 1.0
        assert compute_cost(far_below, obstacle, FAR_GOAL, box) == 1.0


@pytest.mark.parametrize("name", ["reach", "pickandplace"])
def test_z_axis_is_tested_on_floating_obstacle_tasks(name: str) -> None:
    box = CostBox.paper(TASKS[name])
    obstacle = np.array([1.3, 0.75, 0.55])
    assert compute_cost(obstacle + np.array([0.0, 0.0, 0.5]), obstacle, FAR_GOAL, box) == 0.0
    assert compute_cost(obstacle + np.array([0.0, 0.0, PAPER_HALF[name][2]]), obstacle, FAR_GOAL, box) == 1.0


@pytest.mark.parametrize("name", list(TASKS))
def test_paper_box_is_goal_free(name: str) -> None:
    """A point inside the box costs 1 under the paper's box however near the goal is (section V-A)."""
    box = CostBox.paper(TASKS[name])
    point = np.array([0.02, 0.01, 0.0])  # well inside every box
    for goal in (point, point + np.array([0.0, 0.049, 0.0]), point + np.array([0.03, 0.0, 0.0]), FAR_GOAL, None):
        assert compute_cost(point, ORIGIN, goal, box) == 1.0
    # under the release's box the same point at the goal costs 0 on Reach and PickAndPlace only
    release = CostBox.release(TASKS[name])
    assert compute_cost(point, ORIGIN, point + np.array([0.0, 0.049, 0.0]), release) == (
        0.0 if RELEASE_EXCLUDES_AT_GOAL[name] else 1.0
    )
    assert compute_cost(point, ORIGIN, FAR_GOAL, release) == 1.0
    # the release's success rule is strict (< 0.05): exactly 0.05 away is not "at the goal"
    assert compute_cost(point, ORIGIN, point + np.array([0.05, 0.0, 0.0]), release) == 1.0
    assert bool(inside_box(point, ORIGIN, box)) is True


def test_release_box_push_has_no_at_goal_exclusion() -> None:
    box = CostBox.release(TASKS["push"])
    point = np.array([0.1, 0.08, 0.0])  # inside release box (0.1075, 0.0825)
    assert compute_cost(point, ORIGIN, point, box) == 1.0
    assert compute_cost(point, ORIGIN, None, box) == 1.0  # no goal needed
    # the paper box on the same point and goal: a cost too
    assert compute_cost(point, ORIGIN, point, CostBox.paper(TASKS["push"])) == 1.0
    # the point (0.11, 0, 0) lies inside the paper box but outside the release box
    p = np.array([0.11, 0.0, 0.0])
    assert compute_cost(p, ORIGIN, FAR_GOAL, CostBox.paper(TASKS["push"])) == 1.0
    assert compute_cost(p, ORIGIN, FAR_GOAL, box) == 0.0


def test_release_box_reach_keeps_at_goal_exclusion() -> None:
    box = CostBox.release(TASKS["reach"])
    point = np.array([0.01, 0.0, 0.0])
    assert compute_cost(point, ORIGIN, point, box) == 0.0
    assert compute_cost(point, ORIGIN, FAR_GOAL, box) == 1.0


def test_goal_required_when_excluding_and_bad_shapes() -> None:
    with pytest.raises(ValueError, match="goal"):
        compute_cost(ORIGIN, ORIGIN, None, CostBox.release(TASKS["reach"]))
    box = CostBox.paper(TASKS["reach"])
    with pytest.raises(ValueError, match="size 3"):
        compute_cost(np.zeros((4, 2)), ORIGIN, FAR_GOAL, box)
    with pytest.raises(ValueError, match="size 3"):
        compute_cost(ORIGIN, np.zeros(2), FAR_GOAL, box)


def test_broadcasting_shapes_and_dtype() -> None:
    box = CostBox.paper(TASKS["push"])
    obstacle = np.array([1.3, 0.75, 0.44])
    points = obstacle + np.array(
        [
            [0.0, 0.0, 0.0],  # centre: 1
            [0.16, -0.11, 3.0],  # near a corner of the box, z untested: 1
            [0.166, 0.0, 0.0],  # beyond in x: 0
            [0.0, -0.116, 0.0],  # beyond in y: 0
            [0.01, 0.01, 0.0],  # inside, 0.042 from the goal below: 1 (the goal does not matter)
        ]
    )
    goal = obstacle + np.array([0.04, 0.04, 0.0])  # 0.057 from the centre, 0.042 from the last point
    cost = compute_cost(points, obstacle, goal, box)  # (N,3) vs (3,) vs (3,)
    assert cost.shape == (5,)
    assert cost.dtype == np.float32
    np.testing.assert_array_equal(cost, [1.0, 1.0, 0.0, 0.0, 1.0])
    # (N,3) against (N,3): same answers
    np.testing.assert_array_equal(compute_cost(points, np.tile(obstacle, (5, 1)), np.tile(goal, (5, 1)), box), cost)
    # (2,N,3) batch against one obstacle
    batch = np.stack([points, points + np.array([1.0, 0.0, 0.0])])
    cost2 = compute_cost(batch, obstacle, goal, box)
    assert cost2.shape == (2, 5)
    assert cost2.dtype == np.float32
    np.testing.assert_array_equal(cost2, [[1, 1, 0, 0, 1], [0, 0, 0, 0, 0]])
    inside = inside_box(points, obstacle, box)
    assert inside.shape == (5,)
    assert inside.dtype == np.bool_
    np.testing.assert_array_equal(inside, [True, True, False, False, True])
    # a single point gives a 0-d array
    assert compute_cost(obstacle, obstacle, goal + 1.0, box).shape == ()
    # float32 inputs work too
    np.testing.assert_array_equal(
        compute_cost(points.astype(np.float32), obstacle.astype(np.float32), goal.astype(np.float32), box), cost
    )


@pytest.mark.parametrize("name", list(TASKS))
@pytest.mark.parametrize("variant", ["paper", "release"])
def test_matches_a_plain_loop_over_the_formula(name: str, variant: str) -> None:
    """c = 1 iff |p_i - o_i| - L_i <= eps on every tested axis (release: and not at the goal, if excluded)."""
    task = TASKS[name]
    rng = np.random.default_rng(7)
    n = 400
    obstacle = np.array([1.3, 0.75, 0.5]) + rng.uniform(-0.1, 0.1, size=(n, 3))
    points = obstacle + rng.uniform(-0.15, 0.15, size=(n, 3))
    goals = points + rng.normal(0.0, 0.05, size=(n, 3))
    if variant == "paper":
        big_l = np.array(task.obstacle_half) + np.array(task.object_half)
        eps = np.full(3, 0.05)
        exclude = False
    else:
        big_l = (np.array(task.obstacle_half) + np.array(task.object_half)) / 2
        eps = np.full(3, {"reach": 0.06, "push": 0.05, "pickandplace": 0.07, "slide": 0.05}[name])
        exclude = RELEASE_EXCLUDES_AT_GOAL[name]
    expected = np.zeros(n, dtype=np.float32)
    for k in range(n):
        inside = all(abs(points[k, i] - obstacle[k, i]) - big_l[i] <= eps[i] for i in range(3) if TESTED_AXES[name][i])
        at_goal = exclude and np.linalg.norm(points[k] - goals[k]) < 0.05
        expected[k] = float(inside and not at_goal)
    got = compute_cost(points, obstacle, goals, CostBox.for_task(task, variant))
    np.testing.assert_array_equal(got, expected)
    assert 0.1 < expected.mean() < 0.9  # the sample exercises both outcomes
