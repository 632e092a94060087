"""Notebook 07: the baselines' per-sample weights side by side, eq. 8's TD3+BC term, AM-lag's PID multiplier."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.algos.amlag import PIDLagrangian

if TYPE_CHECKING:
    import plotly.graph_objects as go


def baseline_weights(factors: dict[str, NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
    """Per-sample regression weights of one batch under GCSL, WGCSL and GoFAR's form.

    GCSL weights every sample 1; WGCSL uses eq. 7 (``factors["w"]``); GoFAR's chi^2 weight is
    ``relu(A + 1)`` with ``A = r + gamma V(s') - V(s)`` computed here with the same critic
    (a trained GoFAR learns its own V by its dual objective; the form, not its values, is shown).

    Args:
        factors: :func:`rbsl_lab.viz.figures.weight_factors` of a batch (with ``"A"`` and ``"w"``).
    """
    a = factors["A"]
    return {"GCSL": np.ones_like(a), "WGCSL (eq. 7)": factors["w"], "GoFAR form relu(A + 1)": np.maximum(a + 1.0, 0.0)}


def effective_share(w: NDArray[np.float64]) -> float:
    """Kish's effective sample size over the batch size, ``(sum w)^2 / (n sum w^2)``, in (0, 1]."""
    denom = float(w.shape[0] * np.sum(w**2))
    return float(np.sum(w) ** 2 / denom) if denom > 0 else 0.0


def baseline_weights_figure(weights: dict[str, NDArray[np.float64]]) -> go.Figure:
    """Each method's weights normalised to mean 1, with its effective sample share in the legend."""
    import plotly.graph_objects as go

    fig = go.Figure()
    for name, w in weights.items():
        mean = float(w.mean())
        fig.add_trace(go.Box(y=w / mean if mean > 0 else w, name=f"{name}: effective share {effective_share(w):.0%}"))
    fig.update_layout(
        title="Per-sample weight on one batch (normalised to mean 1)",
        yaxis_title="w / mean w",
        template="plotly_white",
        height=380,
        showlegend=False,
    )
    return fig


def pid_trace(
    errors: NDArray[np.float64], kp: float = 10.0, ki: float = 0.003, kd: float = 0.001, init: float = 10.0
) -> NDArray[np.float64]:
    """AM-lag's multiplier after each constraint error ``e = mean Q_C - l'`` (the library's PID Lagrangian)."""
    pid = PIDLagrangian(kp, ki, kd, init)
    return np.array([pid.update(float(e)) for e in errors])


def pid_view(violation: float, satisfied: float, switch_at: int, ki: float, n: int = 4000) -> go.Figure:
    """The multiplier over ``n`` updates: error ``violation`` until ``switch_at``, then ``satisfied``.

    Notebook 07's widget callback.
    """
    import plotly.graph_objects as go

    errors = np.where(np.arange(n) < switch_at, violation, satisfied)
    lam = pid_trace(errors, ki=ki)
    fig = go.Figure(go.Scatter(x=np.arange(1, n + 1), y=lam, name="lambda", line={"color": "#d62728"}))
    fig.add_vline(x=switch_at, line_dash="dot", annotation_text="constraint met from here")
    fig.update_layout(
        title=f"AM-lag's PID multiplier: e = {violation:+g} then {satisfied:+g}, KI = {ki:g}; "
        f"lambda ends at {lam[-1]:.2f}",
        xaxis_title="updates",
        yaxis_title="lambda",
        template="plotly_white",
        height=340,
    )
    return fig
