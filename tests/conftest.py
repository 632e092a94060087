"""Shared set-up for the test suite: headless rendering and a session-wide cache of environments."""

from __future__ import annotations

import os

# Must happen before anything imports mujoco (rendering on a machine without a display).
os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import pytest

import rbsl_lab  # noqa: F401  (registers the rbsl_lab/ environments)
from rbsl_lab.envs import make

EnvFactory = Callable[..., gym.Env[Any, Any]]


@pytest.fixture(scope="session")
def shared_env() -> Iterator[EnvFactory]:
    """``shared_env(task, **options)``: one ``rbsl_lab.envs.make`` instance per (task, options), reused.

    Tests must ``reset(seed=...)`` before use and must not change the model; tests that do
    (rendering, moving bodies) build and close their own environment.
    """
    cache: dict[tuple[str, tuple[tuple[str, Any], ...]], gym.Env[Any, Any]] = {}

    def factory(task: str, **options: Any) -> gym.Env[Any, Any]:
        key = (task, tuple(sorted(options.items())))
        if key not in cache:
            cache[key] = make(task, **options)
        return cache[key]

    yield factory
    for env in cache.values():
        env.close()


@pytest.fixture()
def one_torch_thread() -> Iterator[None]:
    """Run a test with one torch thread (the networks are tiny; one thread is much faster)."""
    import torch

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)
