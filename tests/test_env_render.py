"""Offscreen rendering (EGL): every task renders a real frame, and the obstacle is in it."""

from __future__ import annotations

import gc
from collections.abc import Iterator

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import rbsl_lab
from rbsl_lab.envs import TASKS
from rbsl_lab.envs.fetch_obstacle import FetchObstacleEnv


def close_rendering_env(env: gym.Env) -> None:
    """Close an env and release its MuJoCo render context while its own GL context is current.

    Gymnasium's OffScreenViewer.close() destroys the EGL context but leaves the MjrContext to the
    garbage collector; if that runs later, while another env's context is current, it deletes that
    env's framebuffer and the other env renders black frames. Freeing it here keeps tests independent.
    """
    renderer = getattr(env.unwrapped, "mujoco_renderer", None)
    for viewer in getattr(renderer, "_viewers", {}).values():
        viewer.make_context_current()
        viewer.con.free()
    env.close()
    gc.collect()


@pytest.fixture
def render_env(request: pytest.FixtureRequest) -> Iterator[gym.Env]:
    env = rbsl_lab.envs.make(request.param, render_mode="rgb_array", width=64, height=64)
    yield env
    close_rendering_env(env)


def assert_real_frame(frame: object) -> None:
    assert isinstance(frame, np.ndarray)
    assert frame.shape == (64, 64, 3)
    assert frame.dtype == np.uint8
    # non-trivial content: many colours, neither flat nor black
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50
    assert frame.std() > 10.0
    assert frame.mean() > 20.0


@pytest.mark.parametrize("render_env", list(TASKS), indirect=True)
def test_rgb_frame_shows_the_obstacle(render_env: gym.Env) -> None:
    env = render_env
    env.reset(seed=0)
    frame = env.render()
    assert_real_frame(frame)
    np.testing.assert_array_equal(env.render(), frame)  # same state, same frame

    # move the obstacle (and its cost-box site) out of sight: the frame must change, locally
    u = env.unwrapped
    assert isinstance(u, FetchObstacleEnv)
    body = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_BODY, "obstacle0")
    u.model.body_pos[body, 2] = -1.0
    mujoco.mj_forward(u.model, u.data)
    without = env.render()
    assert_real_frame(without)
    changed = np.any(frame != without, axis=-1)
    assert changed.sum() >= 5, f"only {changed.sum()} pixels changed when the obstacle left"
    assert changed.mean() < 0.25, "the whole frame changed, not just the obstacle"
