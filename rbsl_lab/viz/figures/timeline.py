"""One episode's switching timeline: Q_C per step, the threshold, who acted, which steps cost."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from rbsl_lab.viz.animation import COST_COLOUR, GOAL_COLOUR, RECOVERY_COLOUR
from rbsl_lab.viz.figures.colours import rgb

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from rbsl_lab.viz.episodes import Episode


def switching_timeline(episode: Episode, limit: float) -> go.Figure:
    """One episode step by step: Q_C of pi_g's action, the threshold, who acted, which steps cost.

    Args:
        episode: An RbSL evaluation episode (with ``q_c`` and ``recovery``).
        limit: The agent's threshold ``l'`` (``agent.recovery.limit``).
    """
    import plotly.graph_objects as go

    from rbsl_lab.errors import InvalidOptionError

    if episode.q_c is None or episode.recovery is None:
        raise InvalidOptionError("the episode has no Q_C or switching record (an RbSL evaluation episode is needed)")
    t = np.arange(episode.steps)
    rec = episode.recovery.astype(bool)
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=t, y=episode.q_c, mode="lines", line={"color": "#333333"}, name="Q_C(s, pi_g(s, g), g)"))
    for mask, colour, name in ((~rec, GOAL_COLOUR, "pi_g acted"), (rec, RECOVERY_COLOUR, "pi_r acted")):
        fig.add_trace(
            go.Scatter(
                x=t[mask], y=episode.q_c[mask], mode="markers", marker={"color": rgb(colour), "size": 8}, name=name
            )
        )
    cost = episode.cost > 0.5
    fig.add_trace(
        go.Scatter(
            x=t[cost],
            y=np.zeros(int(cost.sum())),
            mode="markers",
            marker={"color": rgb(COST_COLOUR), "symbol": "x", "size": 10},
            name="step cost (c_t = 1)",
        )
    )
    fig.add_hline(y=limit, line={"dash": "dot", "color": "#555555"}, annotation_text=f"l' = {limit:.3f}")
    fig.update_layout(
        title=episode.label,
        xaxis_title="step t",
        yaxis_title="Q_C",
        template="plotly_white",
        width=900,
        height=380,
    )
    return fig
