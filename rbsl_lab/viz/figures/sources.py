"""Where a figure's inputs come from: a run's agent (queue restored) and an episode's start state."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from rbsl_lab.algos.agent import Agent


def run_agent(run_dir: Path, which: str = "latest") -> Agent:
    """A run's agent with its advantage queue restored (for :func:`weight_factors`' threshold A_hat).

    :func:`rbsl_lab.train.load_agent` restores the networks only; the queue lives in the
    checkpoint's extra state (``latest.pt``; the ``best`` checkpoint has none, so its threshold
    is the queue's empty value, -inf).
    """
    from rbsl_lab.runs import load_checkpoint
    from rbsl_lab.train import load_agent

    _, agent, _ = load_agent(run_dir, which)
    if which == "latest":
        extra = load_checkpoint(run_dir / "checkpoints" / "latest.pt").get("extra", {})
        if extra:
            agent.goal.load_extra_state(extra)
    return agent


def start_observation(task: str, seed: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The first observation ``(obs_dim,)`` and goal ``(3,)`` of the episode that ``seed`` resets to.

    Evaluation episodes store their reset seed (``seed``), so this gives their start state.
    """
    from rbsl_lab.envs import make

    env = make(task)
    obs, _ = env.reset(seed=int(seed))
    env.close()
    return obs["observation"].astype(np.float32), obs["desired_goal"].astype(np.float32)
