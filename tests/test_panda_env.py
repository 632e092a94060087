"""PandaPushObstacle-v0: the Gymnasium contract, the observation layout, cost and reward along rollouts."""

from __future__ import annotations

import gc
import subprocess
import sys
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rbsl_lab
from rbsl_lab.envs import ALL_TASKS, PANDA_PUSH, TASKS, CostBox, compute_cost, get_task, inside_box
from rbsl_lab.envs.panda_obstacle import ACTION_SCALE, MIN_EE_Z, PandaPushObstacleEnv
from rbsl_lab.envs.placement import far_side, sample_scene
from rbsl_lab.errors import InvalidOptionError


@pytest.fixture(scope="module")
def env() -> Iterator[gym.Env]:
    e = rbsl_lab.envs.make("panda_push")
    yield e
    e.close()


def test_registered_beside_the_fetch_tasks() -> None:
    assert "rbsl_lab/PandaPushObstacle-v0" in gym.registry
    assert list(TASKS) == ["reach", "push", "pickandplace", "slide"]  # Table I's four, unchanged
    assert list(ALL_TASKS) == [*TASKS, "panda_push"]
    for name in ("panda_push", "panda", "PandaPushObstacle", "rbsl_lab/PandaPushObstacle-v0"):
        assert get_task(name) is PANDA_PUSH
    assert gym.spec("rbsl_lab/PandaPushObstacle-v0").max_episode_steps == 50


def test_gymnasium_checker_passes() -> None:
    e = gym.make("rbsl_lab/PandaPushObstacle-v0")
    check_env(e.unwrapped, skip_render_check=True)
    e.close()


def test_spaces_and_layout(env: gym.Env) -> None:
    obs, info = env.reset(seed=0)
    assert env.action_space.shape == (4,)
    assert obs["observation"].shape == (PANDA_PUSH.obs_dim,) == (30,)
    o = obs["observation"]
    u: Any = env.unwrapped
    assert isinstance(u, PandaPushObstacleEnv)
    np.testing.assert_array_equal(o[PANDA_PUSH.achieved_goal_slice], obs["achieved_goal"])  # block at 6:9
    np.testing.assert_array_equal(o[PANDA_PUSH.obstacle_slice], u.obstacle_pos)  # obstacle at 18:21
    np.testing.assert_allclose(o[24:27], u.obstacle_pos - o[0:3])
    np.testing.assert_allclose(o[27:30], u.obstacle_pos - o[6:9])
    np.testing.assert_allclose(o[0:3], (-0.05, 0.0, 0.12), atol=2e-3)  # the hand's start
    assert obs["achieved_goal"][2] == pytest.approx(0.02, abs=1e-3)  # block resting on the table (z = 0)
    assert info == {"is_success": 0.0, "cost": 0.0}


def test_reset_is_a_function_of_the_seed(env: gym.Env) -> None:
    a, _ = env.reset(seed=7)
    env.step(np.ones(4, np.float32))
    b, _ = env.reset(seed=7)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def test_reward_and_cost_match_the_vectorised_functions_along_rollouts(env: gym.Env) -> None:
    rng = np.random.default_rng(0)
    u: Any = env.unwrapped
    box = CostBox.paper(PANDA_PUSH)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(50):
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
            ag, g = obs["achieved_goal"], obs["desired_goal"]
            assert r == float(u.compute_reward(ag, g, info))
            assert info["cost"] == float(compute_cost(ag, u.obstacle_pos, g, box))
            assert info["is_success"] == float(np.linalg.norm(ag - g) < 0.05)
            assert not term
        assert trunc  # the TimeLimit wrapper ends the episode at 50 steps


def test_hand_moves_by_the_action_and_stays_above_the_table(env: gym.Env) -> None:
    obs, _ = env.reset(seed=1)
    z0 = obs["observation"][2]
    for _ in range(3):
        obs, *_ = env.step(np.array([0.0, 0.0, -1.0, 0.0], np.float32))
    assert z0 - obs["observation"][2] > 1.5 * ACTION_SCALE  # the weld tracks most of each step
    for _ in range(10):
        obs, *_ = env.step(np.array([0.0, 0.0, -1.0, 0.0], np.float32))
    assert obs["observation"][2] >= MIN_EE_Z - 0.003


def test_scene_rules_hold_over_many_resets() -> None:
    rng = np.random.default_rng(0)
    box = CostBox.paper(PANDA_PUSH)
    start = np.array([-0.05, 0.0, 0.12])
    for _ in range(2000):
        s = sample_scene(PANDA_PUSH, rng, start, 0.02)
        assert s.object_pos is not None
        assert not inside_box(s.goal, s.obstacle_pos, box)
        assert not inside_box(s.object_pos, s.obstacle_pos, box)
        assert all(far_side(s.goal, s.obstacle_pos, s.object_pos, a) for a in (0, 1))
        assert np.hypot(*(s.goal - s.object_pos)[:2]) >= 0.1
        assert s.obstacle_pos[2] == pytest.approx(0.02)
        assert np.all(np.abs(s.goal[:2] - start[:2]) <= 0.15 + 1e-12)


def test_bad_options_are_one_clear_error() -> None:
    with pytest.raises(InvalidOptionError, match="valid options"):
        rbsl_lab.envs.make("panda_push", colour="red")
    with pytest.raises(InvalidOptionError, match="control"):
        rbsl_lab.envs.make("panda_push", control="torque")
    e = rbsl_lab.envs.make("panda_push")
    e.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        e.unwrapped.step(np.zeros(3, np.float32))
    e.close()


def test_joint_control_variant_follows_joint_targets() -> None:
    e = rbsl_lab.envs.make("panda_push", control="joint")
    u: Any = e.unwrapped
    obs, _ = e.reset(seed=0)
    np.testing.assert_allclose(obs["observation"][0:3], (-0.05, 0.0, 0.12), atol=5e-3)
    q = u.data.qpos[u.arm_qpos].copy()
    target = q + np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    for _ in range(10):
        obs, *_ = u.step_joint_targets(target)
    np.testing.assert_allclose(u.data.qpos[u.arm_qpos], target, atol=0.01)
    assert np.isfinite(obs["observation"]).all()
    with pytest.raises(RuntimeError, match="step_joint_targets"):
        u.step(np.zeros(4, np.float32))
    e.close()


def test_renders_an_rgb_frame_with_the_obstacle_in_it() -> None:
    e = rbsl_lab.envs.make("panda_push", render_mode="rgb_array", width=64, height=64)
    e.reset(seed=0)
    frame = e.render()
    assert isinstance(frame, np.ndarray) and frame.shape == (64, 64, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50 and frame.std() > 10.0
    u: Any = e.unwrapped
    u.model.body_pos[u._obstacle_body] = (0.0, 0.0, -5.0)
    import mujoco

    mujoco.mj_forward(u.model, u.data)
    assert not np.array_equal(np.asarray(e.render()), frame)
    e.close()
    gc.collect()


def test_envs_command_lists_it() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", "envs"], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    assert "rbsl_lab/PandaPushObstacle-v0" in out and "panda_push" in out
