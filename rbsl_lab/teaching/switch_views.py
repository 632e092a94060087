"""Notebook 06: eq. 5 re-applied to stored Q_C traces with another limit."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
import torch

from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.algos.switching import switch
from rbsl_lab.envs.tasks import HORIZON
from rbsl_lab.errors import InvalidOptionError
from rbsl_lab.viz.episodes import Episode

if TYPE_CHECKING:
    import plotly.graph_objects as go


def reswitch(episode: Episode, q_c_limit: float) -> Episode:
    """The episode with ``recovery`` recomputed by eq. 5 at threshold ``q_c_limit`` from its stored Q_C.

    The states stay those of the stored rollout: the result says at which of these states pi_r
    would have taken over, not where a rollout at the new limit would have gone afterwards.
    """
    if episode.q_c is None:
        raise InvalidOptionError("the episode has no stored Q_C (an RbSL evaluation episode is needed)")
    mask = switch(torch.as_tensor(episode.q_c), q_c_limit).numpy()
    return dataclasses.replace(episode, recovery=mask)


def recovery_share(episodes: list[Episode], q_c_limit: float) -> float:
    """The share of steps eq. 5 hands to pi_r at ``q_c_limit``, over the stored episodes."""
    masks = [reswitch(e, q_c_limit).recovery for e in episodes]
    return float(np.mean(np.concatenate([m for m in masks if m is not None])))


def switching_view(
    episodes: list[Episode], index: int = 0, limit: float = 1.5, gamma: float = 0.98, absorbing: bool = True
) -> go.Figure:
    """The switching timeline of stored episode ``index`` re-switched at ``limit`` violations per episode.

    ``limit`` is converted to Q_C's scale with :func:`~rbsl_lab.algos.cost_critic.constraint_limit`
    (the widget's callback in notebook 06).
    """
    from rbsl_lab.viz.figures import switching_timeline

    q_limit = constraint_limit(limit, gamma, HORIZON, absorbing)
    ep = reswitch(episodes[index], q_limit)
    fig = switching_timeline(ep, q_limit)
    share = recovery_share(episodes, q_limit)
    fig.update_layout(
        title=f"episode {ep.index}: l = {limit:g} per episode -> l' = {q_limit:.3f}; "
        f"pi_r would act on {share:.0%} of all stored steps"
    )
    return fig
