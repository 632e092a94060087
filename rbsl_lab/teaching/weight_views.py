"""Notebook 03: eq. 7's three factors on a real batch, each toggled, and the advantage queue's percentile."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from numpy.typing import NDArray

from rbsl_lab.algos.batch import Batch, TransitionSampler
from rbsl_lab.algos.weights import AdvantageQueue
from rbsl_lab.data.mixtures import mix
from rbsl_lab.teaching.assets import task_data

if TYPE_CHECKING:
    import plotly.graph_objects as go

FACTORS: tuple[str, ...] = ("gamma^(t'-t)", "clip(exp(A))", "eps(A)")


def agent_batch(agent: Any, batch_size: int, seed: int = 0) -> Batch:
    """A relabelled batch of the agent's own training data (its task and mixture), drawn as training draws it."""
    cfg = agent.cfg
    expert, random = task_data(cfg.task)
    ds = mix(expert, random, cfg.mix)
    sampler = TransitionSampler(
        ds, None, cfg.relabel_prob, cfg.critic_original_share, cfg.unsafe_end_rule, cfg.offset_all_rows
    )
    return sampler.sample(np.random.default_rng(seed), batch_size)


def toggled_weight(factors: dict[str, NDArray[np.float64]], use: dict[str, bool]) -> NDArray[np.float64]:
    """The product of the factors switched on in ``use`` (1 where none is), ``(B,)``."""
    w = np.ones_like(factors["A"])
    for name in FACTORS:
        if use.get(name, True):
            w = w * factors[name]
    return w


def top_share(w: NDArray[np.float64], top: float = 0.2) -> float:
    """The share of the total weight carried by the heaviest ``top`` fraction of samples."""
    k = max(1, round(top * w.shape[0]))
    total = float(w.sum())
    return float(np.sort(w)[-k:].sum() / total) if total > 0 else 0.0


def weight_toggle_view(factors: dict[str, NDArray[np.float64]], discount: bool, clip_exp: bool, eps: bool) -> go.Figure:
    """Histogram of the weight with each factor of eq. 7 on or off (notebook 03's widget callback)."""
    import plotly.graph_objects as go

    use = dict(zip(FACTORS, (discount, clip_exp, eps), strict=True))
    w = toggled_weight(factors, use)
    on = [n for n in FACTORS if use[n]] or ["none (every sample weight 1)"]
    fig = go.Figure(go.Histogram(x=w, nbinsx=50, marker_color="#1f77b4"))
    fig.update_layout(
        title=f"w = {' * '.join(on)}: the top 20% of samples carry {top_share(w):.0%} of the weight",
        xaxis_title="weight w",
        yaxis_title="samples",
        template="plotly_white",
        height=340,
    )
    return fig


def queue_trace(
    adv: NDArray[np.float64], n_batches: int, batch_size: int, baw_delta: float, baw_max: float = 80.0, seed: int = 0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The queue's percentile and threshold A_hat after each of ``n_batches`` batches drawn from ``adv``.

    Returns:
        ``(percentile (n,), threshold (n,))``.
    """
    rng = np.random.default_rng(seed)
    queue = AdvantageQueue(size=50_000, baw_delta=baw_delta, baw_max=baw_max)
    pct, thr = np.zeros(n_batches), np.zeros(n_batches)
    for i in range(n_batches):
        thr[i] = queue.update(torch.from_numpy(rng.choice(adv, size=batch_size)))
        pct[i] = queue.percentile
    return pct, thr


def queue_view(adv: NDArray[np.float64], baw_delta: float, n_batches: int = 400, batch_size: int = 256) -> go.Figure:
    """The rising percentile and the threshold it gives (notebook 03's widget callback)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    pct, thr = queue_trace(adv, n_batches, batch_size, baw_delta)
    x = np.arange(1, n_batches + 1)
    fig = make_subplots(rows=1, cols=2, subplot_titles=("percentile K (rises by baw_delta per batch)", "A_hat"))
    fig.add_trace(go.Scatter(x=x, y=pct, name="K", line={"color": "#9467bd"}), row=1, col=1)
    fig.add_trace(go.Scatter(x=x, y=thr, name="A_hat", line={"color": "#1f77b4"}), row=1, col=2)
    fig.update_xaxes(title_text="batches")
    above = float(np.mean(adv > thr[-1]))
    fig.update_layout(
        title=f"baw_delta = {baw_delta:g}: after {n_batches} batches {above:.0%} of the advantages lie above A_hat",
        template="plotly_white",
        height=340,
        showlegend=False,
    )
    return fig


def with_threshold(
    factors: dict[str, NDArray[np.float64]], threshold: float, eps: float = 0.05
) -> dict[str, NDArray[np.float64]]:
    """The factors with ``eps(A)`` (and ``w``) recomputed for another threshold ``A_hat``.

    The shipped checkpoint holds the networks but not the advantage queue, so notebook 03
    rebuilds ``A_hat`` with :func:`queue_trace` and applies it here.
    """
    out = dict(factors)
    out["eps(A)"] = np.where(factors["A"] > threshold, 1.0, eps)
    out["w"] = out["gamma^(t'-t)"] * out["clip(exp(A))"] * out["eps(A)"]
    return out
