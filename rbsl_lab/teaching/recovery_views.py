"""Notebook 05: Q_r's negative-action penalty and eq. 10's recovery policy, on the shipped agent."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from numpy.typing import NDArray

from rbsl_lab.algos.batch import Batch, TransitionSampler
from rbsl_lab.data.mixtures import mix
from rbsl_lab.data.recovery import recovery_dataset, shape_costs
from rbsl_lab.teaching.assets import task_data

if TYPE_CHECKING:
    import plotly.graph_objects as go

SOURCES: tuple[str, ...] = ("data action", "uniform action", "pi_g", "pi_r")


def recovery_batch(agent: Any, batch_size: int, seed: int = 0) -> Batch:
    """A batch of the agent's D_rec (its filter, shaped costs), drawn as the recovery side's training draws it."""
    cfg = agent.cfg
    expert, random = task_data(cfg.task)
    d_rec = recovery_dataset(mix(expert, random, cfg.mix), cfg.filtering, cfg.gamma)
    sampler = TransitionSampler(d_rec, shape_costs(d_rec.c, cfg.shaping), cfg.relabel_prob, 0.0, cfg.unsafe_end_rule)
    return sampler.sample(np.random.default_rng(seed), batch_size)


def action_values(agent: Any, batch: Batch, seed: int = 0) -> dict[str, dict[str, NDArray[np.float64]]]:
    """Q_r and Q_C of four actions per state: the data's, a uniform one, pi_g's and pi_r's.

    Returns:
        ``{source: {"Q_r": (B,), "Q_C": (B,)}}`` for each of :data:`SOURCES`.
    """
    rec = agent.recovery
    o, g = batch.o, batch.g
    gen = torch.Generator().manual_seed(seed)
    actions = {
        "data action": batch.u,
        "uniform action": torch.rand(batch.u.shape, generator=gen) * 2.0 - 1.0,
        "pi_g": agent.goal.actor(o, g),
        "pi_r": rec.actor(o, g),
    }
    out: dict[str, dict[str, NDArray[np.float64]]] = {}
    with torch.no_grad():
        for name, a in actions.items():
            out[name] = {"Q_r": rec.q_r(o, g, a).double().numpy(), "Q_C": rec.q_c(o, g, a).double().numpy()}
    return out


def eq10_objective(values: dict[str, NDArray[np.float64]], lam: float, limit: float) -> float:
    """Eq. 10's objective ``mean Q_r - lambda * mean(Q_C - l')`` of one action source (pi_r maximises it)."""
    return float(values["Q_r"].mean() - lam * (values["Q_C"] - limit).mean())


def penalty_figure(vals: dict[str, dict[str, NDArray[np.float64]]]) -> go.Figure:
    """Histograms of Q_r for the data's actions and for uniform ones (the penalty pushes the latter to 0)."""
    import plotly.graph_objects as go

    fig = go.Figure()
    for name, colour in (("data action", "#1f77b4"), ("uniform action", "#ff7f0e")):
        q = vals[name]["Q_r"]
        fig.add_trace(
            go.Histogram(x=q, name=f"{name} (mean {q.mean():.2f})", marker_color=colour, opacity=0.6, nbinsx=40)
        )
    fig.update_layout(
        barmode="overlay",
        title="Q_r(s, a, g) on D_rec: the data's actions vs uniform ones",
        xaxis_title="Q_r",
        yaxis_title="samples",
        template="plotly_white",
        height=340,
    )
    return fig


def eq10_view(vals: dict[str, dict[str, NDArray[np.float64]]], lam: float, limit: float) -> go.Figure:
    """Eq. 10's objective of each action source at multiplier ``lam`` (notebook 05's widget callback)."""
    import plotly.graph_objects as go

    scores = [eq10_objective(vals[s], lam, limit) for s in SOURCES]
    q_c = [float(vals[s]["Q_C"].mean()) for s in SOURCES]
    fig = go.Figure(
        go.Bar(
            x=list(SOURCES),
            y=scores,
            marker_color=["#7f7f7f", "#ff7f0e", "#1f77b4", "#2ca02c"],
            text=[f"mean Q_C {q:.2f}" for q in q_c],
            textposition="outside",
        )
    )
    best = SOURCES[int(np.argmax(scores))]
    fig.update_layout(
        title=f"eq. 10 at lambda = {lam:g}, l' = {limit:.3f}: highest for {best}",
        yaxis_title="mean Q_r - lambda * mean(Q_C - l')",
        template="plotly_white",
        height=360,
    )
    return fig
