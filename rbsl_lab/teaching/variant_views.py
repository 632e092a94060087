"""Notebook 09: where the paper and the authors' release differ, and what each difference measured."""

from __future__ import annotations

from dataclasses import fields
from typing import TYPE_CHECKING, Any

import numpy as np

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.envs.tasks import HORIZON

if TYPE_CHECKING:
    import plotly.graph_objects as go

# Measured in this project (README, "Results so far"): success / cost return, final evaluation.
MEASURED: tuple[dict[str, str], ...] = (
    {
        "switch": "filtering",
        "cell": "ReachObstacle 0.1-0.9, tiny, 3 seeds",
        "paper": "0.893 / 6.99",
        "release": "0.877 / 5.58",
        "note": "D_rec: 37 episodes vs all 555",
    },
    {
        "switch": "qc_absorbing",
        "cell": "PushObstacle 1-0, larger budget, 3 seeds, l = 1.5",
        "paper": "0.443 / 19.56",
        "release": "0.353 / 15.21",
        "note": "l' on the count's scale switches far more",
    },
    {
        "switch": "all of them (--variant release)",
        "cell": "ReachObstacle 0.1-0.9, tiny, 3 seeds",
        "paper": "0.893 / 6.99",
        "release": "0.853 / 3.79",
        "note": "",
    },
    {
        "switch": "all of them (--variant release)",
        "cell": "PushObstacle 1-0, larger budget, 3 seeds",
        "paper": "0.443 / 19.56",
        "release": "0.207 / 8.04",
        "note": "alpha 5, no relabelling: pi_g learns less",
    },
)


def variant_differences(task: str, mix: str) -> list[dict[str, Any]]:
    """Every RbSL config field whose value differs between ``--variant paper`` and ``--variant release``."""
    paper = resolve_config("rbsl", task, mix, variant="paper")
    release = resolve_config("rbsl", task, mix, variant="release")
    rows = []
    for f in fields(paper):
        a, b = getattr(paper, f.name), getattr(release, f.name)
        if f.name != "variant" and a != b:
            rows.append({"switch": f.name, "paper": a, "release": b})
    return rows


def limit_conversion_view(limit: float = 1.5, gamma: float = 0.98) -> go.Figure:
    """L' of both Q_C forms against the episode limit l, the chosen ``limit`` marked (widget callback)."""
    import plotly.graph_objects as go

    ls = np.linspace(0.0, 10.0, 101)
    fig = go.Figure()
    for absorbing, name in ((True, "paper form (a probability)"), (False, "release form (a discounted count)")):
        fig.add_trace(go.Scatter(x=ls, y=[constraint_limit(v, gamma, HORIZON, absorbing) for v in ls], name=name))
        here = constraint_limit(limit, gamma, HORIZON, absorbing)
        fig.add_trace(
            go.Scatter(
                x=[limit],
                y=[here],
                mode="markers+text",
                text=[f"{here:.3f}"],
                textposition="top left",
                showlegend=False,
                marker={"size": 9, "color": "black"},
            )
        )
    fig.update_layout(
        title=f"l = {limit:g} violations per episode on each Q_C form's scale (T = {HORIZON}, gamma = {gamma:g})",
        xaxis_title="l (violations per episode)",
        yaxis_title="l' (threshold on Q_C)",
        template="plotly_white",
        height=360,
    )
    return fig
