"""WGCSL's weight factors (paper eq. 7) on a batch, and their histograms."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import plotly.graph_objects as go
    from torch import Tensor

    from rbsl_lab.algos.agent import Agent
    from rbsl_lab.algos.batch import Batch


def weight_factors(agent: Agent, batch: Batch) -> dict[str, NDArray[np.float64]]:
    """The factors of WGCSL's weight (eq. 7) on a batch, as the goal policy's update forms them.

    ``gamma^(t' - t)`` (relabelling offset), ``clip(exp(A), 0, adv_clip)`` and ``eps(A)``
    (1 above the advantage threshold A_hat, else ``eps``; all 1 when ``use_eps`` is off), and
    their product ``w``. The threshold is the agent's queue's current one.

    Args:
        agent: A WGCSL or RbSL agent (a goal critic is needed).
        batch: A relabelled batch.

    Returns:
        Each factor ``(B,)`` by name, plus ``"A"`` (the advantages) and ``"w"``.
    """
    import torch

    from rbsl_lab.algos.goal_policy import GoalPolicy
    from rbsl_lab.algos.weights import advantage

    goal = agent.goal
    if not isinstance(goal, GoalPolicy) or not goal.uses_critic:
        from rbsl_lab.errors import InvalidOptionError

        raise InvalidOptionError(f"{agent.cfg.algo} has no WGCSL weights (needs wgcsl or rbsl)")
    cfg = agent.cfg
    with torch.no_grad():
        v_next = goal.critic_target(batch.o2, batch.g, goal.actor_target(batch.o2, batch.g))
        q_pi = goal.critic(batch.o, batch.g, goal.actor(batch.o, batch.g))
        adv: Tensor = advantage(batch.r, v_next, q_pi, cfg.gamma)
    threshold = goal.queue.threshold()
    a = adv.double().numpy()
    discount = cfg.gamma ** batch.offset.double().numpy()
    exp_a = np.clip(np.exp(a), 0.0, cfg.adv_clip)
    eps = np.where(a > threshold, 1.0, cfg.eps) if cfg.use_eps else np.ones_like(a)
    return {"A": a, "gamma^(t'-t)": discount, "clip(exp(A))": exp_a, "eps(A)": eps, "w": discount * exp_a * eps}


def weight_histograms(
    factors: dict[str, NDArray[np.float64]], title: str = "WGCSL weight factors (eq. 7)"
) -> go.Figure:
    """One histogram per factor of :func:`weight_factors` (the advantage left out)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names = [k for k in factors if k != "A"]
    fig = make_subplots(rows=1, cols=len(names), subplot_titles=names)
    for col, name in enumerate(names, start=1):
        fig.add_trace(go.Histogram(x=factors[name], nbinsx=40, name=name, showlegend=False), row=1, col=col)
    fig.update_yaxes(title_text="samples", col=1)
    fig.update_layout(title=title, template="plotly_white", width=300 * len(names), height=350, bargap=0.02)
    return fig
