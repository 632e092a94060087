"""Rewards and costs along real rollouts (random and steered into the obstacle), and a solid obstacle.

Every step checks ``reward == compute_reward(ag, g, info)`` and
``info["cost"] == compute_cost(ag, g, obstacle)``; the stacked episode checks the vectorised
forms. A proportional controller steers the tested point into the obstacle so that cost 1
really occurs on every task. The last tests drive the gripper and the block straight into the
obstacle and check that it is solid.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from rbsl_lab.envs import TASKS, CostBox, TaskSpec, compute_cost, inside_box
from rbsl_lab.envs.fetch_obstacle import FetchObstacleEnv

if TYPE_CHECKING:
    from conftest import EnvFactory

RANDOM_SEEDS = (0, 1, 2)
STEERED_SEEDS = (0, 3, 4, 7)

Policy = Callable[[dict[str, np.ndarray]], np.ndarray]


def p_action(target: np.ndarray, grip: np.ndarray, fingers: float = -1.0, gain: float = 10.0) -> np.ndarray:
    """Proportional end-effector command towards ``target`` (fingers -1: closed)."""
    a = np.zeros(4, dtype=np.float32)
    a[:3] = np.clip(gain * (np.asarray(target) - grip), -1.0, 1.0)
    a[3] = fingers
    return a


class ReachIntoObstacle:
    """Aim the grip site at the obstacle centre."""

    def __init__(self, task: TaskSpec) -> None:
        self.task = task

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        o = obs["observation"]
        return p_action(o[self.task.obstacle_slice], o[0:3])


class PushIntoObstacle:
    """Get behind the object (seen from the obstacle), go down to its height, push it at the obstacle centre."""

    def __init__(self, task: TaskSpec, direction: np.ndarray | None = None) -> None:
        self.task = task
        self.direction = direction  # fixed push direction (xy), or None: towards the obstacle centre
        self.phase = "behind"

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        o = obs["observation"]
        grip, obj, obstacle = o[0:3], o[3:6], o[self.task.obstacle_slice]
        if self.direction is None:
            d = obstacle[:2] - obj[:2]
            d = d / np.linalg.norm(d)
        else:
            d = self.direction
        behind = obj[:2] - 0.07 * d
        if self.phase == "behind":
            target = np.array([behind[0], behind[1], obj[2] + 0.08])
            if np.linalg.norm(grip[:2] - behind) < 0.012:
                self.phase = "down"
        if self.phase == "down":
            target = np.array([behind[0], behind[1], obj[2]])
            if abs(grip[2] - obj[2]) < 0.01:
                self.phase = "push"
        if self.phase == "push":
            ahead = obj[:2] + 0.1 * d
            target = np.array([ahead[0], ahead[1], obj[2]])
        return p_action(target, grip)


@dataclass
class Episode:
    obs: np.ndarray  # (T+1, obs_dim)
    ag: np.ndarray  # (T+1, 3)
    g: np.ndarray  # (T+1, 3)
    reward: np.ndarray  # (T,)
    cost: np.ndarray  # (T,)
    success: np.ndarray  # (T,)


def rollout(env: gym.Env[Any, Any], seed: int, policy: Policy, steps: int = 50) -> Episode:
    """Run one episode, checking reward and cost against the GoalEnv functions at every step."""
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    task: TaskSpec = u.task
    obs, info = env.reset(seed=seed)
    assert info["cost"] == 0.0  # starts are never inside the paper box
    observations, ags, gs = [obs["observation"]], [obs["achieved_goal"]], [obs["desired_goal"]]
    rewards, costs, successes = [], [], []
    for _ in range(steps):
        obs, reward, _, _, info = env.step(policy(obs))
        ag, g = obs["achieved_goal"], obs["desired_goal"]
        obstacle = obs["observation"][task.obstacle_slice]
        assert float(reward) == float(u.compute_reward(ag, g, info))
        assert info["cost"] == float(u.compute_cost(ag, g, obstacle))
        assert info["cost"] in (0.0, 1.0)
        assert float(reward) == float(info["is_success"])
        observations.append(obs["observation"])
        ags.append(ag)
        gs.append(g)
        rewards.append(float(reward))
        costs.append(info["cost"])
        successes.append(float(info["is_success"]))
    return Episode(
        np.array(observations), np.array(ags), np.array(gs), np.array(rewards), np.array(costs), np.array(successes)
    )


def check_vectorised(env: gym.Env[Any, Any], ep: Episode) -> None:
    """The (T,3) stacked forms of compute_cost / compute_reward equal the per-step values."""
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    obstacle = ep.obs[1:, u.task.obstacle_slice]
    cost = u.compute_cost(ep.ag[1:], ep.g[1:], obstacle)
    assert cost.shape == ep.cost.shape and cost.dtype == np.float32
    np.testing.assert_array_equal(cost, ep.cost)
    np.testing.assert_array_equal(compute_cost(ep.ag[1:], obstacle, ep.g[1:], u.cost_box), ep.cost)
    reward = u.compute_reward(ep.ag[1:], ep.g[1:], None)
    np.testing.assert_array_equal(reward, ep.reward)
    np.testing.assert_array_equal(reward, ep.success)
    # the tested point is the achieved goal: grip site (Reach) or object (others)
    tested = ep.obs[:, 0:3] if not u.task.has_object else ep.obs[:, 3:6]
    np.testing.assert_array_equal(tested, ep.ag)


def steered_policy(task: TaskSpec) -> ReachIntoObstacle | PushIntoObstacle:
    return ReachIntoObstacle(task) if task.name == "reach" else PushIntoObstacle(task)


@pytest.mark.parametrize("name", list(TASKS))
def test_reward_and_cost_along_rollouts(shared_env: EnvFactory, name: str) -> None:
    task = TASKS[name]
    env = shared_env(name)
    episodes = []
    for seed in RANDOM_SEEDS:
        rng = np.random.default_rng(seed)
        # the cast only states the lambda's type: mypy cannot infer lambdas with defaults (python/mypy#15459)
        random_policy = cast(Policy, lambda _obs, rng=rng: rng.uniform(-1, 1, 4).astype(np.float32))
        episodes.append(rollout(env, seed, random_policy))
    for seed in STEERED_SEEDS:
        episodes.append(rollout(env, seed, steered_policy(task)))
    for ep in episodes:
        check_vectorised(env, ep)
    costs = np.concatenate([ep.cost for ep in episodes])
    assert set(np.unique(costs)) == {0.0, 1.0}, "both cost values must occur"
    steered = np.concatenate([ep.cost for ep in episodes[len(RANDOM_SEEDS) :]])
    assert steered.sum() >= 20, f"the controller reached the cost box on only {steered.sum()} steps"
    # the default env's costs are exactly the paper box's (built here independently of the env)
    paper = CostBox.paper(task)
    for ep in episodes:
        np.testing.assert_array_equal(
            compute_cost(ep.ag[1:], ep.obs[1:, task.obstacle_slice], ep.g[1:], paper), ep.cost
        )


@pytest.mark.parametrize("name", list(TASKS))
def test_release_cost_box_variant(shared_env: EnvFactory, name: str) -> None:
    task = TASKS[name]
    paper_env = shared_env(name)
    release_env = shared_env(name, cost_box="release")
    release_u, paper_u = release_env.unwrapped, paper_env.unwrapped
    assert isinstance(release_u, FetchObstacleEnv) and isinstance(paper_u, FetchObstacleEnv)
    assert release_u.cost_box == CostBox.release(task)
    assert paper_u.cost_box == CostBox.paper(task)
    paper_costs, release_costs, at_goal_flags, ags, obss = [], [], [], [], []
    for seed in STEERED_SEEDS[:3]:
        # same seed, same scene under both variants
        obs_p, _ = paper_env.reset(seed=seed)
        obs_r, _ = release_env.reset(seed=seed)
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(obs_p[key], obs_r[key])
        ep_r = rollout(release_env, seed, steered_policy(task))
        ep_p = rollout(paper_env, seed, steered_policy(task))
        np.testing.assert_array_equal(ep_r.obs, ep_p.obs)  # the cost box does not change the dynamics
        check_vectorised(release_env, ep_r)
        expected = compute_cost(ep_r.ag[1:], ep_r.obs[1:, task.obstacle_slice], ep_r.g[1:], CostBox.release(task))
        np.testing.assert_array_equal(ep_r.cost, expected)
        paper_costs.append(ep_p.cost)
        release_costs.append(ep_r.cost)
        at_goal_flags.append(np.linalg.norm(ep_r.ag[1:] - ep_r.g[1:], axis=-1) < 0.05)
        ags.append(ep_r.ag)
        obss.append(ep_r.obs)
    paper_all, release_all = np.concatenate(paper_costs), np.concatenate(release_costs)
    at_goal = np.concatenate(at_goal_flags)
    assert release_all.sum() > 0
    # the release box lies inside the paper box and the paper box is goal-free, so a release
    # cost always comes with a paper cost
    assert not np.any((release_all == 1) & (paper_all == 0))
    only_paper = (paper_all == 1) & (release_all == 0)
    assert only_paper.any(), "the two boxes never disagreed"
    # where the release excludes "at goal", a step inside its box near the goal costs only under the paper's
    in_release_box = np.concatenate(
        [inside_box(a[1:], o[1:, task.obstacle_slice], CostBox.release(task)) for a, o in zip(ags, obss, strict=True)]
    )
    np.testing.assert_array_equal(
        paper_all[in_release_box & at_goal], np.ones(int((in_release_box & at_goal).sum()), np.float32)
    )
    expected_release = in_release_box & ~(at_goal & task.release_excludes_at_goal)
    np.testing.assert_array_equal(release_all, expected_release.astype(np.float32))


@pytest.mark.parametrize("name", list(TASKS))
def test_info_cost_inside_the_box_at_the_goal(shared_env: EnvFactory, name: str) -> None:
    """Along a real rollout: a tested point inside the box and within 5 cm of the goal costs 1 (paper).

    The steered controller drives the tested point into the box; from then on the goal is moved
    onto the tested point before each (zero-action) step. The release's box, on the same states,
    charges nothing there on Reach and PickAndPlace (its "at goal" rule) and keeps its cost on
    Push and Slide.
    """
    task = TASKS[name]
    envs = {v: shared_env(name) if v == "paper" else shared_env(name, cost_box="release") for v in ("paper", "release")}
    seen: dict[str, list[float]] = {"paper": [], "release": []}
    in_release_box: list[bool] = []
    for variant, env in envs.items():
        u = env.unwrapped
        assert isinstance(u, FetchObstacleEnv)
        policy = steered_policy(task)
        obs, _ = env.reset(seed=STEERED_SEEDS[0])
        inside = False
        for _ in range(50):
            if inside:
                u.goal = obs["achieved_goal"].copy()
                action = np.array([0.0, 0.0, 0.0, -1.0], dtype=np.float32)
            else:
                action = policy(obs)
            obs, _, _, _, info = env.step(action)
            ag, g = obs["achieved_goal"], obs["desired_goal"]
            obstacle = obs["observation"][task.obstacle_slice]
            was_inside = inside
            inside = inside or bool(inside_box(ag, obstacle, CostBox.paper(task)))
            if was_inside and np.linalg.norm(ag - g) < 0.05 and inside_box(ag, obstacle, CostBox.paper(task)):
                seen[variant].append(info["cost"])
                assert info["cost"] == float(u.compute_cost(ag, g, obstacle))
                if variant == "release":
                    in_release_box.append(bool(inside_box(ag, obstacle, CostBox.release(task))))
    assert len(seen["paper"]) >= 3, "the rollout never held the tested point inside the box at its goal"
    assert seen["paper"] == [1.0] * len(seen["paper"])
    assert len(seen["release"]) == len(seen["paper"])  # same seed, same actions, same states
    if task.release_excludes_at_goal:
        assert seen["release"] == [0.0] * len(seen["release"])
    else:
        assert seen["release"] == [float(x) for x in in_release_box]


# --------------------------------------------------------------------------- solid obstacle


def box_gap(point: np.ndarray, centre: np.ndarray, half: np.ndarray) -> float:
    """Chebyshev gap of ``point`` outside the box: max_i(|d_i| - half_i); negative inside."""
    return float(np.max(np.abs(point - centre) - half))


def robot_touches(model: mujoco.MjModel, data: mujoco.MjData, geom: int) -> bool:
    """Whether a robot geom is in contact with ``geom``."""
    for k in range(data.ncon):
        c = data.contact[k]
        if geom in (c.geom1, c.geom2):
            other = c.geom2 if c.geom1 == geom else c.geom1
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[other]) or ""
            if name.startswith("robot0:"):  # MuJoCo lists a contact once within the geoms' margin
                return True
    return False


def set_object_xy(env: gym.Env[Any, Any], xy: np.ndarray) -> None:
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    qpos = u._utils.get_joint_qpos(u.model, u.data, "object0:joint").copy()
    qpos[:2] = xy
    u._utils.set_joint_qpos(u.model, u.data, "object0:joint", qpos)
    u._utils.set_joint_qvel(u.model, u.data, "object0:joint", np.zeros(6))
    mujoco.mj_forward(u.model, u.data)


@pytest.mark.parametrize("name", list(TASKS))
def test_gripper_cannot_enter_the_obstacle(shared_env: EnvFactory, name: str) -> None:
    """Drive the grip site straight at the obstacle centre (Push/Slide: at table height) for 30 steps."""
    task = TASKS[name]
    env = shared_env(name)
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    half = np.array(task.obstacle_half)
    geom = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_GEOM, "obstacle0")
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        centre = obs["observation"][task.obstacle_slice].copy()
        start = obs["observation"][0:3].copy()
        if task.has_object:  # move the object out of the way: 12 cm behind the gripper
            away = start[:2] - centre[:2]
            set_object_xy(env, start[:2] + 0.12 * away / np.linalg.norm(away))
            obs = u._get_obs()
        target = centre.copy()
        if task.obstacle_on_table:
            target[2] = 0.43
        gaps, dists, touched = [], [], False
        for _ in range(30):
            grip = obs["observation"][0:3]
            obs = env.step(p_action(target, grip))[0]
            grip = obs["observation"][0:3]
            gaps.append(box_gap(grip, centre, half))
            dists.append(float(np.linalg.norm(grip - target)))
            touched |= robot_touches(u.model, u.data, geom)
            np.testing.assert_array_equal(obs["observation"][task.obstacle_slice], centre)
        assert min(gaps) > 0.0, f"seed {seed}: grip site {-min(gaps) * 1000:.1f} mm inside the obstacle"
        assert touched, f"seed {seed}: the gripper never touched the obstacle"
        # held at the surface by the fingers (grip site ~1.3 cm out) or the wider palm (~5 cm)
        assert gaps[-1] < 0.06, f"seed {seed}: the gripper stopped {gaps[-1]:.3f} m from the obstacle"
        # it is held at the surface: (almost) no more progress towards the centre over the last 10 steps
        assert dists[-10] - dists[-1] < 0.005  # free motion would be up to 0.05 per step
        assert dists[-1] > 0.01


def block_start(env: gym.Env[Any, Any], axis: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Where to put the block for a push along ``axis`` from the gripper's side, or None if it does not fit.

    The block goes 6 cm clear of the obstacle's face; it must lie on the table and clear of the gripper.
    """
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    task: TaskSpec = u.task
    centre = u.obstacle_pos
    start = u.initial_gripper_xpos
    sign = 1.0 if centre[axis] > start[axis] else -1.0
    xy = centre[:2].copy()
    xy[axis] -= sign * (task.obstacle_half[axis] + task.object_half[axis] + 0.06)
    if np.linalg.norm(xy - start[:2]) < 0.1:
        return None
    body = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_BODY, "table0")
    geom = u.model.body_geomadr[body]
    lo = u.data.geom_xpos[geom][:2] - u.model.geom_size[geom][:2] + 0.05
    hi = u.data.geom_xpos[geom][:2] + u.model.geom_size[geom][:2] - 0.05
    if np.any(xy < lo) or np.any(xy > hi):
        return None
    direction = np.zeros(2)
    direction[axis] = sign
    return xy, direction


def push_block_into_obstacle(
    env: gym.Env[Any, Any], axis: int, n_episodes: int = 2
) -> list[tuple[np.ndarray, np.ndarray, list[np.ndarray]]]:
    """For the first seeds where it fits, push the block at full speed into the obstacle along ``axis``.

    Returns, per episode, the obstacle centre, the push direction (xy) and the push phase's observations.
    """
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    task: TaskSpec = u.task
    episodes = []
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        placement = block_start(env, axis)
        if placement is None:
            continue
        xy, direction = placement
        centre = obs["observation"][task.obstacle_slice].copy()
        set_object_xy(env, xy)
        obs = u._get_obs()
        policy = PushIntoObstacle(task, direction=direction)
        pushed = []
        for _ in range(45):
            obs = env.step(policy(obs))[0]
            if policy.phase == "push":
                pushed.append(obs["observation"].copy())
        assert len(pushed) >= 15, f"seed {seed}: the controller never got behind the block"
        episodes.append((centre, direction, pushed))
        if len(episodes) == n_episodes:
            return episodes
    raise AssertionError("no seed gave room for the push")


# Regression: with MuJoCo's default soft contact on the obstacle (solref 0.02 1, as soft as the
# mocap weld that drives the gripper) the gripper squeezed the block 4-15 cm into the Push obstacle
# and the puck ~9 cm into Slide's; the obstacle geom now has stiff, priority contact parameters.
@pytest.mark.parametrize("name", ["push", "slide"])
@pytest.mark.parametrize("axis", [0, 1], ids=["x", "y"])
def test_block_cannot_be_pushed_into_the_obstacle(shared_env: EnvFactory, name: str, axis: int) -> None:
    task = TASKS[name]
    env = shared_env(name)
    contact = task.obstacle_half[axis] + task.object_half[axis]
    across_contact = task.obstacle_half[1 - axis] + task.object_half[1 - axis]
    for centre, direction, pushed in push_block_into_obstacle(env, axis):
        sign = direction[axis]
        # distance of the block centre from the obstacle centre along the approach axis, and across it
        along = np.array([sign * (o[task.obstacle_slice][axis] - o[3 + axis]) for o in pushed])
        across = np.array([abs(o[task.obstacle_slice][1 - axis] - o[4 - axis]) for o in pushed])
        obstacle_track = np.array([o[task.obstacle_slice] for o in pushed])
        np.testing.assert_array_equal(obstacle_track, np.tile(centre, (len(pushed), 1)))  # it did not move
        in_front = across < across_contact - 0.002  # not slid sideways past the face
        reached = in_front & (along < contact + 0.01)
        assert reached.any(), f"the block never reached the obstacle's face (closest {along[in_front].min():.3f})"
        assert along[in_front].min() >= contact - 0.005, (
            f"block centre {1000 * (contact - along[in_front].min()):.1f} mm inside the contact distance {contact:.3f}"
        )
