"""Environment contract: Gymnasium's checker, seeding, observation layout, horizon, bad input."""

from __future__ import annotations

from typing import TYPE_CHECKING

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rbsl_lab
from rbsl_lab.envs import TASKS, UnknownTaskError, get_task
from rbsl_lab.envs.fetch_obstacle import FetchObstacleEnv
from rbsl_lab.errors import InvalidOptionError, RbslError

if TYPE_CHECKING:
    from conftest import EnvFactory

OBS_DIM = {"reach": 19, "push": 37, "pickandplace": 37, "slide": 37}
OBSTACLE_INDEX = {"reach": 10, "push": 25, "pickandplace": 25, "slide": 25}


def seeded_actions(seed: int, n: int = 50) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, 4)).astype(np.float32)


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value is")
@pytest.mark.parametrize("name", list(TASKS))
def test_gymnasium_env_checker(name: str) -> None:
    env = rbsl_lab.envs.make(name)
    try:
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


@pytest.mark.parametrize("name", list(TASKS))
def test_registered_ids_and_spaces(name: str) -> None:
    task = TASKS[name]
    assert task.env_id in gym.registry
    assert task.env_id == f"rbsl_lab/Fetch{task.title}-v0"
    env = gym.make(task.env_id)
    try:
        assert env.spec is not None and env.spec.max_episode_steps == 50
        assert isinstance(env.observation_space, gym.spaces.Dict)
        assert isinstance(env.action_space, gym.spaces.Box)
        assert env.observation_space["observation"].shape == (OBS_DIM[name],)
        assert env.observation_space["achieved_goal"].shape == (3,)
        assert env.observation_space["desired_goal"].shape == (3,)
        assert env.action_space.shape == (4,)
        np.testing.assert_array_equal(env.action_space.low, -1.0)
        np.testing.assert_array_equal(env.action_space.high, 1.0)
        assert type(env.unwrapped).__name__ == f"Fetch{task.title}Env"
    finally:
        env.close()


@pytest.mark.parametrize("name", list(TASKS))
def test_same_seed_same_episode(shared_env: EnvFactory, name: str) -> None:
    env_a = shared_env(name)
    env_b = rbsl_lab.envs.make(name)  # a fresh instance: no state shared with env_a
    try:
        actions = seeded_actions(11)
        obs_a, _ = env_a.reset(seed=42)
        obs_b, _ = env_b.reset(seed=42)
        traj_a, traj_b = [obs_a], [obs_b]
        for a in actions:
            traj_a.append(env_a.step(a)[0])
            traj_b.append(env_b.step(a)[0])
        for oa, ob in zip(traj_a, traj_b, strict=True):
            for key in ("observation", "achieved_goal", "desired_goal"):
                np.testing.assert_array_equal(oa[key], ob[key])
        # the episode is not trivially constant: the gripper moved
        assert np.linalg.norm(traj_a[-1]["observation"][:3] - traj_a[0]["observation"][:3]) > 0.01
        # a second reset of the same instance with the same seed gives the same start again
        again, _ = env_a.reset(seed=42)
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(again[key], obs_a[key])
    finally:
        env_b.close()


@pytest.mark.parametrize("name", list(TASKS))
def test_different_seeds_different_scenes(shared_env: EnvFactory, name: str) -> None:
    env = shared_env(name)
    task = TASKS[name]
    obstacles, goals, objects = [], [], []
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        obstacles.append(tuple(obs["observation"][task.obstacle_slice]))
        goals.append(tuple(obs["desired_goal"]))
        objects.append(tuple(obs["observation"][3:6]))
    assert len(set(obstacles)) == 6
    assert len(set(goals)) == 6
    if task.has_object:
        assert len(set(objects)) == 6


@pytest.mark.parametrize("name", list(TASKS))
def test_observation_layout(shared_env: EnvFactory, name: str) -> None:
    task = TASKS[name]
    env = shared_env(name)
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    assert task.obs_dim == OBS_DIM[name]
    assert task.obstacle_slice == slice(OBSTACLE_INDEX[name], OBSTACLE_INDEX[name] + 3)
    i = OBSTACLE_INDEX[name]
    geom = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_GEOM, "obstacle0")
    grip_site = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
    assert geom >= 0 and grip_site >= 0
    obs, _ = env.reset(seed=5)
    first_obstacle = obs["observation"][i : i + 3].copy()
    actions = seeded_actions(5, 15)
    for k in range(len(actions) + 1):
        o = obs["observation"]
        assert o.shape == (OBS_DIM[name],)
        np.testing.assert_array_equal(o[i : i + 3], u.obstacle_pos)
        np.testing.assert_allclose(o[i : i + 3], u.data.geom_xpos[geom], atol=1e-12)
        np.testing.assert_array_equal(o[i : i + 3], first_obstacle)  # static for the whole episode
        np.testing.assert_allclose(o[i + 3 : i + 6], 0.0, atol=1e-9)  # yaw never randomised
        np.testing.assert_allclose(o[0:3], u.data.site_xpos[grip_site], atol=1e-12)
        np.testing.assert_allclose(o[i + 6 : i + 9], o[i : i + 3] - o[0:3], atol=1e-12)
        if task.has_object:
            obj_site = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_SITE, "object0")
            np.testing.assert_allclose(o[3:6], u.data.site_xpos[obj_site], atol=1e-12)
            np.testing.assert_allclose(o[i + 9 : i + 12], o[i : i + 3] - o[3:6], atol=1e-12)
            np.testing.assert_array_equal(obs["achieved_goal"], o[3:6])
        else:
            np.testing.assert_array_equal(obs["achieved_goal"], o[0:3])
        if k < len(actions):
            obs = env.step(actions[k])[0]
    # the relative entries really moved with the gripper (not a constant copy)
    assert np.linalg.norm(obs["observation"][0:3] - u.initial_gripper_xpos) > 0.01


@pytest.mark.parametrize("name", list(TASKS))
def test_obstacle_geom_and_object_size(shared_env: EnvFactory, name: str) -> None:
    task = TASKS[name]
    u = shared_env(name).unwrapped
    assert isinstance(u, FetchObstacleEnv)
    model = u.model
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "obstacle0")
    assert model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX
    np.testing.assert_allclose(model.geom_size[geom], task.obstacle_half, atol=1e-12)
    assert model.geom_contype[geom] & model.geom_conaffinity[geom]  # collides like the stock geoms
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "obstacle0")
    assert model.geom_bodyid[geom] == body
    assert model.body_jntnum[body] == 0  # static, moved through body_pos
    if task.has_object:
        obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "object0")
        size = model.geom_size[obj]
        if model.geom_type[obj] == mujoco.mjtGeom.mjGEOM_CYLINDER:  # Slide's puck: radius, half-height
            np.testing.assert_allclose(task.object_half, (size[0], size[0], size[1]), atol=1e-12)
        else:
            assert model.geom_type[obj] == mujoco.mjtGeom.mjGEOM_BOX
            np.testing.assert_allclose(task.object_half, size, atol=1e-12)


@pytest.mark.parametrize("name", list(TASKS))
def test_horizon_truncates_exactly_at_step_50(shared_env: EnvFactory, name: str) -> None:
    env = shared_env(name)
    env.reset(seed=0)
    zero = np.zeros(4, dtype=np.float32)
    for t in range(1, 51):
        _, _, terminated, truncated, _ = env.step(zero)
        assert terminated is False
        assert truncated is (t == 50), f"step {t}"


# --------------------------------------------------------------------------- bad input


def test_unknown_task_lists_valid_names() -> None:
    with pytest.raises(UnknownTaskError) as err:
        rbsl_lab.envs.make("pusher")
    message = str(err.value)
    assert "pusher" in message
    for name in ("reach", "push", "pickandplace", "slide"):
        assert name in message
    assert isinstance(err.value, RbslError) and isinstance(err.value, ValueError)


@pytest.mark.parametrize(
    "alias",
    ["push", "PushObstacle", "FetchPushObstacle-v0", "rbsl_lab/FetchPushObstacle-v0", " PUSH ", "pushobstacle"],
)
def test_get_task_aliases_push(alias: str) -> None:
    assert get_task(alias) is TASKS["push"]


@pytest.mark.parametrize(
    "alias", ["pick", "pickandplace", "PickAndPlaceObstacle", "rbsl_lab/FetchPickAndPlaceObstacle-v0"]
)
def test_get_task_aliases_pick(alias: str) -> None:
    assert get_task(alias) is TASKS["pickandplace"]


@pytest.mark.parametrize("bad", ["pusher", "", "FetchPush-v4", "reach2"])
def test_get_task_rejects(bad: str) -> None:
    with pytest.raises(UnknownTaskError):
        get_task(bad)


def test_unknown_option_lists_valid_options() -> None:
    with pytest.raises(InvalidOptionError) as err:
        rbsl_lab.envs.make("push", foo=1)
    message = str(err.value)
    assert "foo" in message
    for option in ("cost_box", "render_mode", "width", "height", "default_camera_config"):
        assert option in message
    # the same through gymnasium.make with the registered id
    with pytest.raises(InvalidOptionError):
        gym.make("rbsl_lab/FetchReachObstacle-v0", bar=2)


def test_bad_cost_box_lists_variants() -> None:
    with pytest.raises(InvalidOptionError) as err:
        rbsl_lab.envs.make("push", cost_box="bogus")
    message = str(err.value)
    assert "bogus" in message and "paper" in message and "release" in message
