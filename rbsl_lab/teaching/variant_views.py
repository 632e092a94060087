"""Notebook 09: where the paper and the authors' release differ, and what each difference measured."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.envs.tasks import HORIZON

if TYPE_CHECKING:
    import plotly.graph_objects as go

#: The README's published runs (``bash scripts/readme_results.sh``, copied by its ``publish`` step).
RESULTS_ROOT = Path(__file__).resolve().parents[2] / "results" / "readme"

#: (switch, study folder, evaluation) -> the other side of the comparison, as in the README.
_COMPARISONS: tuple[tuple[str, str, str, str, str, str], ...] = (
    ("D_rec filtering (--set filtering=release)", "ReachObstacle 0.1-0.9, tiny", "reach", "final", "reach_filtering",
     "final"),
    ("all of them (--variant release)", "ReachObstacle 0.1-0.9, tiny", "reach", "final", "reach_release", "final"),
    ("switching off (pi_g alone; paper variant)", "ReachObstacle 0.1-0.9, tiny", "reach", "final", "reach", "pi_g"),
    ("switching off (pi_g alone; paper variant)", "PushObstacle 1-0, larger budget", "push", "final", "push", "pi_g"),
)  # fmt: skip


def measured_effects(root: Path = RESULTS_ROOT) -> list[dict[str, str]]:
    """The README's measured effect of each deviation, read from the published run files.

    Args:
        root: The published results (``results/readme``: one folder per study, one per run).

    Returns:
        One row per comparison: ``switch``, ``cell``, ``default`` and ``changed`` as "success /
        cost return" (mean over seeds of RbSL's final evaluations), ``seeds``; empty when the
        results are not there (an installed package without the checkout).
    """
    from rbsl_lab.results import rbsl_evaluations

    rows = []
    for switch, cell, base_study, base_eval, other_study, other_eval in _COMPARISONS:
        base = rbsl_evaluations(root / base_study, base_eval)
        other = rbsl_evaluations(root / other_study, other_eval)
        if not base or not other:
            continue
        rows.append({
            "switch": switch,
            "cell": cell,
            "default": _pair(base),
            "changed": _pair(other),
            "seeds": str(len(base)),
        })  # fmt: skip
    return rows


def _pair(evaluations: list[dict[str, float]]) -> str:
    success = np.mean([e["eval/success"] for e in evaluations])
    cost = np.mean([e["eval/cost_return"] for e in evaluations])
    return f"{success:.3f} / {cost:.2f}"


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
