"""Notebook 04: the cost critic's two target forms (eq. 9) on a stored episode, and the Q_C map."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.algos.cost_critic import constraint_limit, q_c_max
from rbsl_lab.envs.tasks import HORIZON

if TYPE_CHECKING:
    import plotly.graph_objects as go


def q_c_along_episode(c: NDArray[Any], gamma: float, absorbing: bool) -> NDArray[np.float64]:
    """Q_C of each step of one episode if its actions were replayed: eq. 9 backed up from the end.

    ``Q_t = c_t + (1 - c_t) gamma Q_{t+1}`` (absorbing, the paper) or ``c_t + gamma Q_{t+1}``
    (the release), ``Q_T = 0`` after the last step.

    Args:
        c: Costs ``(T,)``.
        gamma: Discount.
        absorbing: Which form.

    Returns:
        ``(T,)`` values.
    """
    c = np.asarray(c, dtype=np.float64)
    q = np.zeros(c.shape[0] + 1)
    for t in range(c.shape[0] - 1, -1, -1):
        carry = (1.0 - c[t]) if absorbing else 1.0
        q[t] = min(c[t] + carry * gamma * q[t + 1], q_c_max(gamma, absorbing))
    result: NDArray[np.float64] = q[:-1]
    return result


def q_c_forms_figure(c: NDArray[Any], gamma: float = 0.98, limit: float = 1.5, title: str = "") -> go.Figure:
    """Both forms of eq. 9 along one episode, each with its threshold ``l'`` for ``limit`` violations per episode."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    c = np.asarray(c, dtype=np.float64)
    t = np.arange(c.shape[0])
    fig = make_subplots(
        rows=1,
        cols=2,
        subplot_titles=(
            "paper: c + (1 - c) γ Q' (a probability, in [0, 1])",
            "release: c + γ Q' (a discounted count, in [0, 50])",
        ),
    )
    for col, absorbing in ((1, True), (2, False)):
        q = q_c_along_episode(c, gamma, absorbing)
        lim = constraint_limit(limit, gamma, HORIZON, absorbing)
        fig.add_trace(
            go.Scatter(
                x=t,
                y=q,
                mode="lines+markers",
                name="Q_C" if col == 1 else "Q_C (release)",
                line={"color": "#1f77b4" if absorbing else "#9467bd"},
            ),
            row=1,
            col=col,
        )
        fig.add_trace(
            go.Scatter(
                x=t,
                y=np.full(t.shape, lim),
                mode="lines",
                name=f"l' = {lim:.3f}",
                line={"dash": "dot", "color": "black"},
            ),
            row=1,
            col=col,
        )
        costly = t[c > 0]
        fig.add_trace(
            go.Scatter(
                x=costly,
                y=np.zeros(costly.shape),
                mode="markers",
                name="c_t = 1",
                marker={"color": "#d62728", "symbol": "square", "size": 7},
                showlegend=col == 1,
            ),
            row=1,
            col=col,
        )
    fig.update_xaxes(title_text="step t")
    fig.update_layout(
        title=title or f"Eq. 9's two forms on one episode (limit {limit:g} violations per episode)",
        template="plotly_white",
        height=360,
    )
    return fig


def q_c_map_view(
    agent: Any, obs: NDArray[Any], goal: NDArray[Any], plane: str = "xy", limit: float = 1.5, n: int = 41
) -> go.Figure:
    """The Q_C map of ``agent`` around the obstacle with the contour of ``limit`` violations per episode.

    The widget's callback in notebook 04: ``limit`` is converted to the agent's Q_C scale.
    """
    import dataclasses

    from rbsl_lab.viz.figures import q_c_grid, q_c_map

    cfg = agent.cfg
    grid = q_c_grid(agent, cfg.task, obs, goal, plane=plane, n=n)
    q_limit = constraint_limit(limit, cfg.gamma, HORIZON, cfg.qc_absorbing)
    grid = dataclasses.replace(grid, limit=q_limit)
    return q_c_map(
        grid, cfg.task, title=f"Q_C(s, pi_g(s, g), g), {plane} slice; contour l' = {q_limit:.3f} (l = {limit:g})"
    )
