"""Scene sampling rules (REFERENCE section 1) over many draws: obstacle, object start, goal, table.

Two layers: 300 draws per task of the pure sampler ``rbsl_lab.envs.placement.sample_scene`` with
the gripper starts of the stock Fetch scenes, and 50 real resets per task of the MuJoCo
environments (which also checks that the grown table carries every on-table goal).
The rule values are written out here from the reference, not read from the TaskSpec table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from rbsl_lab.envs import TASKS, CostBox, TaskSpec, inside_box
from rbsl_lab.envs.fetch_obstacle import FetchObstacleEnv
from rbsl_lab.envs.placement import Scene, sample_scene

if TYPE_CHECKING:
    from conftest import EnvFactory

TABLE_TOP = 0.4


@dataclass(frozen=True)
class Rules:
    """REFERENCE section 1, one task's column."""

    obstacle_xy: tuple[float, float]  # obstacle xy - gripper start in [low, high]
    obstacle_min_start: float
    obstacle_min_object: float
    obstacle_z: tuple[float, float] | None  # centre z range, or None: on the table
    obj_range: float
    goal_xy: tuple[tuple[float, float], tuple[float, float]]  # goal - start, per axis
    goal_z: str  # "reach", "table", "table_or_air"
    goal_min_start: float
    goal_min_object: float
    goal_min_obstacle: float
    far_side_axes: tuple[int, ...]


RULES = {
    "reach": Rules(
        obstacle_xy=(-0.15, 0.15), obstacle_min_start=0.1, obstacle_min_object=0.0, obstacle_z=(0.45, 0.62),
        obj_range=0.0, goal_xy=((-0.2, 0.2), (-0.2, 0.2)), goal_z="reach",
        goal_min_start=0.0, goal_min_object=0.0, goal_min_obstacle=0.07, far_side_axes=(0, 1),
    ),
    "push": Rules(
        obstacle_xy=(-0.15, 0.15), obstacle_min_start=0.1, obstacle_min_object=0.15, obstacle_z=None,
        obj_range=0.15, goal_xy=((-0.27, 0.27), (-0.27, 0.27)), goal_z="table",
        goal_min_start=0.05, goal_min_object=0.1, goal_min_obstacle=0.15, far_side_axes=(0, 1),
    ),
    "pickandplace": Rules(
        obstacle_xy=(-0.15, 0.15), obstacle_min_start=0.1, obstacle_min_object=0.1, obstacle_z=(0.45, 0.62),
        obj_range=0.15, goal_xy=((-0.23, 0.23), (-0.23, 0.23)), goal_z="table_or_air",
        goal_min_start=0.0, goal_min_object=0.0, goal_min_obstacle=0.0, far_side_axes=(0, 1),
    ),
    "slide": Rules(
        obstacle_xy=(-0.15, 0.2), obstacle_min_start=0.1, obstacle_min_object=0.1, obstacle_z=None,
        obj_range=0.1, goal_xy=((0.4 - 0.3, 0.4 + 0.3), (-0.3, 0.3)), goal_z="table",
        goal_min_start=0.0, goal_min_object=0.0, goal_min_obstacle=0.2, far_side_axes=(1,),
    ),
}  # fmt: skip

# Gripper starts (initial_gripper_xpos) and object resting heights of the stock Fetch scenes;
# test_env_starts_match_the_pure_test_inputs checks them against the real environments.
STARTS = {
    "reach": (np.array([1.3418337, 0.74910102, 0.53473237]), 0.0),
    "push": (np.array([1.36312667, 0.74909933, 0.41601132]), 0.4248922232488584),
    "pickandplace": (np.array([1.3419337, 0.74910104, 0.53473238]), 0.4248922232488584),
    "slide": (np.array([1.01327141, 0.74915319, 0.41550024]), 0.4199995542266115),
}

N_PURE = 300
N_ENV = 50


def xy_dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.hypot(a[0] - b[0], a[1] - b[1]))


def check_scene(task: TaskSpec, scene: Scene, start: np.ndarray, object_z: float) -> None:
    """Assert every placement and goal rule of one scene."""
    r = RULES[task.name]
    tol = 1e-9
    obstacle, goal = scene.obstacle_pos, scene.goal
    # obstacle xy window and distances
    lo, hi = r.obstacle_xy
    assert np.all(obstacle[:2] - start[:2] >= lo - tol) and np.all(obstacle[:2] - start[:2] <= hi + tol)
    assert xy_dist(obstacle, start) >= r.obstacle_min_start
    # obstacle z
    if r.obstacle_z is None:
        assert obstacle[2] == pytest.approx(TABLE_TOP + task.obstacle_half[2], abs=tol)
    else:
        assert r.obstacle_z[0] - tol <= obstacle[2] <= r.obstacle_z[1] + tol
    # object start
    if task.has_object:
        obj = scene.object_pos
        assert obj is not None
        assert np.all(np.abs(obj[:2] - start[:2]) <= r.obj_range + tol)
        assert xy_dist(obj, start) >= 0.1
        assert obj[2] == pytest.approx(object_z, abs=tol)
        assert xy_dist(obstacle, obj) >= r.obstacle_min_object
        if task.name == "slide":
            assert obstacle[0] - obj[0] >= 0.1
        tested_start = obj
    else:
        assert scene.object_pos is None
        tested_start = start
    # goal window
    for axis in (0, 1):
        glo, ghi = r.goal_xy[axis]
        assert glo - tol <= goal[axis] - start[axis] <= ghi + tol
    if r.goal_z == "reach":
        assert abs(goal[2] - start[2]) <= 0.15 + tol
    elif r.goal_z == "table":
        assert goal[2] == pytest.approx(object_z, abs=tol)
    else:
        assert goal[2] == pytest.approx(object_z, abs=tol) or object_z < goal[2] <= object_z + 0.45 + tol
    # goal distances
    assert xy_dist(goal, start) >= r.goal_min_start
    if task.has_object:
        assert xy_dist(goal, tested_start) >= r.goal_min_object
    assert xy_dist(goal, obstacle) >= r.goal_min_obstacle
    # far side of the obstacle from the tested point's start, on the required axes
    for axis in r.far_side_axes:
        assert (goal[axis] - obstacle[axis]) * (obstacle[axis] - tested_start[axis]) > 0.0, f"axis {axis}"
    # rbsl_lab's rule: neither the goal nor the tested point's start inside the paper box
    box = CostBox.paper(task)
    assert not bool(inside_box(goal, obstacle, box))
    assert not bool(inside_box(tested_start, obstacle, box))


def test_task_table_matches_reference() -> None:
    """The TaskSpec numbers the samplers and the env use are those of REFERENCE section 1."""
    halves = {
        "reach": (0.04, 0.04, 0.06),
        "push": (0.09, 0.04, 0.04),
        "pickandplace": (0.08, 0.03, 0.06),
        "slide": (0.04, 0.04, 0.04),
    }
    for name, task in TASKS.items():
        r = RULES[name]
        assert task.obstacle_half == halves[name]
        assert (task.obstacle_xy_low, task.obstacle_xy_high) == r.obstacle_xy
        assert task.obstacle_on_table is (r.obstacle_z is None)
        assert task.obstacle_min_dist_start == r.obstacle_min_start
        assert task.goal_min_dist_obstacle == r.goal_min_obstacle
        assert task.goal_far_side_axes == r.far_side_axes
    assert [t.obs_dim for t in TASKS.values()] == [19, 37, 37, 37]
    assert [t.release_cost_eps for t in TASKS.values()] == [0.06, 0.05, 0.07, 0.05]
    assert [t.target_range for t in TASKS.values()][1:] == [0.27, 0.23, 0.3]
    assert TASKS["slide"].target_offset == (0.4, 0.0, 0.0)


@pytest.mark.parametrize("name", list(TASKS))
def test_pure_sampler_rules(name: str) -> None:
    task = TASKS[name]
    start, object_z = STARTS[name]
    rng = np.random.default_rng(12345)
    scenes = [sample_scene(task, rng, start, object_z) for _ in range(N_PURE)]
    for scene in scenes:
        check_scene(task, scene, start, object_z)
    obstacles = np.array([s.obstacle_pos for s in scenes])
    goals = np.array([s.goal for s in scenes])
    # the draws spread over their windows (a sampler stuck on one layout would pass the rules)
    assert np.all(np.ptp(obstacles[:, :2], axis=0) > 0.15)
    assert np.all(np.ptp(goals[:, :2], axis=0) > 0.3)
    assert len({tuple(np.round(o, 6)) for o in obstacles}) == N_PURE
    if name == "pickandplace":
        in_air = goals[:, 2] > object_z + 1e-9
        assert 0.3 < in_air.mean() < 0.85  # half are lifted before rejection
        assert goals[:, 2].max() > object_z + 0.3
    if name == "reach":
        assert np.ptp(goals[:, 2]) > 0.2
    if task.obstacle_z_range != (0.0, 0.0) and not task.obstacle_on_table:
        assert np.ptp(obstacles[:, 2]) > 0.12


@pytest.mark.parametrize("name", list(TASKS))
def test_pure_sampler_is_a_function_of_the_generator(name: str) -> None:
    task = TASKS[name]
    start, object_z = STARTS[name]
    a = [sample_scene(task, np.random.default_rng(3), start, object_z) for _ in range(2)]
    b = sample_scene(task, np.random.default_rng(3), start, object_z)
    c = sample_scene(task, np.random.default_rng(4), start, object_z)
    np.testing.assert_array_equal(a[0].obstacle_pos, b.obstacle_pos)
    np.testing.assert_array_equal(a[0].goal, b.goal)
    assert not np.array_equal(c.obstacle_pos, b.obstacle_pos)
    assert not np.array_equal(c.goal, b.goal)


# --------------------------------------------------------------------------- real environments


def table_extent(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) corners of the table0 body's first geom (an axis-aligned box) in world coordinates."""
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "table0")
    assert body >= 0
    geom = model.body_geomadr[body]
    assert model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.geom_xmat[geom].reshape(3, 3), np.eye(3), atol=1e-12)
    centre, half = data.geom_xpos[geom].copy(), model.geom_size[geom].copy()
    return centre - half, centre + half


@pytest.fixture(scope="module")
def stock_tables() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    import gymnasium_robotics
    from gymnasium_robotics.envs.fetch.fetch_env import MujocoFetchEnv

    gym.register_envs(gymnasium_robotics)
    out = {}
    for name, task in TASKS.items():
        env = gym.make(task.plain_id)
        plain = env.unwrapped
        assert isinstance(plain, MujocoFetchEnv)
        out[name] = table_extent(plain.model)
        env.close()
    return out


@pytest.mark.parametrize("name", list(TASKS))
def test_env_starts_match_the_pure_test_inputs(shared_env: EnvFactory, name: str) -> None:
    env = shared_env(name)
    env.reset(seed=0)
    start, object_z = STARTS[name]
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    np.testing.assert_allclose(u.initial_gripper_xpos, start, atol=1e-6)
    if TASKS[name].has_object:
        assert u.height_offset == pytest.approx(object_z, abs=1e-9)


@pytest.mark.parametrize("name", list(TASKS))
def test_table_grows_on_the_far_side_only(
    shared_env: EnvFactory, stock_tables: dict[str, tuple[np.ndarray, np.ndarray]], name: str
) -> None:
    task = TASKS[name]
    u = shared_env(name).unwrapped
    assert isinstance(u, FetchObstacleEnv)
    lo, hi = table_extent(u.model)
    stock_lo, stock_hi = stock_tables[name]
    assert lo[0] == pytest.approx(stock_lo[0], abs=1e-9)  # near edge (robot side) unchanged
    assert hi[0] == pytest.approx(stock_hi[0] + task.table_far_growth, abs=1e-9)
    np.testing.assert_allclose(lo[1:], stock_lo[1:], atol=1e-9)
    np.testing.assert_allclose(hi[1:], stock_hi[1:], atol=1e-9)
    assert hi[2] == pytest.approx(TABLE_TOP, abs=1e-9)
    if name in ("push", "pickandplace"):
        assert task.table_far_growth > 0.0


@pytest.mark.parametrize("name", list(TASKS))
def test_env_resets_follow_the_rules(shared_env: EnvFactory, name: str) -> None:
    task = TASKS[name]
    env = shared_env(name)
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    lo, hi = table_extent(u.model)
    margin = np.array(task.object_half[:2])
    start, object_z = u.initial_gripper_xpos.copy(), float(getattr(u, "height_offset", 0.0))
    on_table_goals = 0
    for seed in range(N_ENV):
        obs, info = env.reset(seed=seed)
        scene = u.scene
        check_scene(task, scene, start, object_z)
        np.testing.assert_array_equal(obs["desired_goal"], scene.goal)
        np.testing.assert_array_equal(obs["observation"][task.obstacle_slice], scene.obstacle_pos)
        if task.has_object:
            assert scene.object_pos is not None
            np.testing.assert_allclose(obs["achieved_goal"], scene.object_pos, atol=1e-6)
            assert np.all(scene.object_pos[:2] >= lo[:2] + margin) and np.all(scene.object_pos[:2] <= hi[:2] - margin)
        else:
            np.testing.assert_allclose(obs["achieved_goal"], start, atol=1e-5)
        assert info["cost"] == 0.0
        if task.has_object and abs(scene.goal[2] - object_z) < 1e-9:
            on_table_goals += 1
            g = scene.goal[:2]
            assert np.all(g >= lo[:2] + margin) and np.all(g <= hi[:2] - margin), f"goal {g} off the table {lo}, {hi}"
    if task.has_object:
        assert on_table_goals >= 10
