"""Hindsight relabelling to future achieved goals (paper eq. 6) and transition sampling.

A transition ``(s_t, a_t, s_{t+1})`` of episode ``i`` gets the goal ``g' = phi(s_{t'})`` of a
future state, ``t'`` uniform in ``t+1 .. T`` (an index into the ``T+1`` achieved goals), with
probability ``prob``; its reward becomes ``1[||phi(s_{t+1}) - g'|| < 0.05]``. The paper adds one
rule: a trajectory whose last state ``s_T`` lies in the unsafe area keeps its original goal on
every one of its transitions. A dataset stores ``c_t = cost(s_{t+1})``, so that is the episode's
last cost, ``c_{T-1} = 1`` (with the paper's goal-free cost, exactly "``s_T`` is inside the cost
box"). The release has no such rule (``unsafe_end_rule=False``).

Everything here is numpy and vectorised over the batch; the random draws are separated from the
arithmetic (``relabel_from_uniforms``) so that exact values can be checked by hand.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Relabelled:
    """The goals of a sampled batch after relabelling.

    Attributes:
        goal: Goals ``(B, 3)``: ``ag[ep, t_future]`` where relabelled, else the original ``g[ep, t]``.
        t_future: Future indices ``(B,)`` in ``t+1 .. T`` (also drawn where not relabelled).
        relabelled: ``(B,)`` whether the goal was replaced.
        offset: ``(B,)`` ``t_future - t`` where relabelled, else 0 (the exponent of gamma in eq. 7).
    """

    goal: NDArray[np.float32]
    t_future: NDArray[np.int64]
    relabelled: NDArray[np.bool_]
    offset: NDArray[np.int64]


def sample_transitions(
    rng: np.random.Generator, n_episodes: int, horizon: int, batch_size: int
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Uniform episode and step indices ``(ep (B,), t (B,))``, ``t`` in ``0 .. T-1``."""
    ep = rng.integers(0, n_episodes, size=batch_size)
    t = rng.integers(0, horizon, size=batch_size)
    return ep, t


def relabel_from_uniforms(
    ag: NDArray[np.float32],
    g: NDArray[np.float32],
    ep: NDArray[np.int64],
    t: NDArray[np.int64],
    u_relabel: NDArray[np.float64],
    u_future: NDArray[np.float64],
    prob: float,
    unsafe_end: NDArray[np.bool_] | None = None,
) -> Relabelled:
    """Eq. 6 given the uniform draws.

    Args:
        ag: Achieved goals ``(N, T+1, 3)``.
        g: Original goals ``(N, T, 3)``.
        ep: Episode indices ``(B,)``.
        t: Step indices ``(B,)``.
        u_relabel: Uniforms ``(B,)`` in [0, 1): relabel where ``u_relabel < prob``.
        u_future: Uniforms ``(B,)`` in [0, 1): ``t' = t + 1 + floor(u_future * (T - t))``.
        prob: Relabelling probability.
        unsafe_end: ``(N,)`` episodes that end in the unsafe area (kept with their goal), or
            ``None`` for no such rule.

    Returns:
        The relabelled goals and indices.
    """
    horizon = g.shape[1]
    t_future = t + 1 + np.floor(u_future * (horizon - t)).astype(np.int64)
    t_future = np.minimum(t_future, horizon)
    relabelled = u_relabel < prob
    if unsafe_end is not None:
        relabelled &= ~unsafe_end[ep]
    goal = np.where(relabelled[:, None], ag[ep, t_future], g[ep, t]).astype(np.float32)
    offset = np.where(relabelled, t_future - t, 0)
    return Relabelled(goal=goal, t_future=t_future, relabelled=relabelled, offset=offset)


def relabel(
    rng: np.random.Generator,
    ag: NDArray[np.float32],
    g: NDArray[np.float32],
    ep: NDArray[np.int64],
    t: NDArray[np.int64],
    prob: float,
    unsafe_end: NDArray[np.bool_] | None = None,
) -> Relabelled:
    """Eq. 6 with fresh uniform draws from ``rng`` (see :func:`relabel_from_uniforms`)."""
    u_relabel: NDArray[np.float64] = rng.random(size=int(ep.shape[0]))
    u_future: NDArray[np.float64] = rng.random(size=int(ep.shape[0]))
    return relabel_from_uniforms(ag, g, ep, t, u_relabel, u_future, prob, unsafe_end)
