"""Notebook 02: eq. 6's relabelled goals for one stored episode and step, in 3-D."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.algos.relabel import relabel
from rbsl_lab.data.dataset import EpisodeDataset
from rbsl_lab.envs.cost import CostBox
from rbsl_lab.envs.tasks import get_task
from rbsl_lab.errors import InvalidOptionError

if TYPE_CHECKING:
    import plotly.graph_objects as go


@dataclass(frozen=True)
class RelabelDemo:
    """``n`` draws of eq. 6 for one transition ``(episode, step)``.

    Attributes:
        episode: Episode index.
        step: Step ``t``.
        goals: The goals after relabelling ``(n, 3)``.
        t_future: Drawn future indices ``(n,)``.
        relabelled: ``(n,)`` whether each draw replaced the goal.
        unsafe_end: Whether the episode ends in the cost box (the paper's rule keeps its goal).
    """

    episode: int
    step: int
    goals: NDArray[np.float32]
    t_future: NDArray[np.int64]
    relabelled: NDArray[np.bool_]
    unsafe_end: bool


def unsafe_endings(ds: EpisodeDataset) -> NDArray[np.bool_]:
    """``(N,)`` episodes whose last stored cost is 1 (``s_T`` in the cost box)."""
    ends: NDArray[np.bool_] = ds.c[:, -1] > 0
    return ends


def relabel_demo(
    ds: EpisodeDataset, episode: int, step: int, prob: float = 1.0, unsafe_rule: bool = True, n: int = 24, seed: int = 0
) -> RelabelDemo:
    """Draw eq. 6 ``n`` times for transition ``step`` of ``episode`` (with or without the unsafe-ending rule)."""
    horizon = ds.r.shape[1]
    if not 0 <= episode < ds.r.shape[0]:
        raise InvalidOptionError(f"episode {episode} out of range 0..{ds.r.shape[0] - 1}")
    if not 0 <= step < horizon:
        raise InvalidOptionError(f"step {step} out of range 0..{horizon - 1}")
    ends = unsafe_endings(ds)
    ep = np.full(n, episode, dtype=np.int64)
    t = np.full(n, step, dtype=np.int64)
    out = relabel(np.random.default_rng(seed), ds.ag, ds.g, ep, t, prob, ends if unsafe_rule else None)
    return RelabelDemo(episode, step, out.goal, out.t_future, out.relabelled, bool(ends[episode]))


def box_lines(centre: NDArray[np.float64], half: NDArray[np.float64]) -> tuple[list[float | None], ...]:
    """The 12 edges of a box as ``(xs, ys, zs)`` polylines separated by ``None`` (for plotly's Scatter3d)."""
    xs: list[float | None] = []
    ys: list[float | None] = []
    zs: list[float | None] = []
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(corners[i] != corners[j]) == 1:
                for k in (i, j):
                    p = centre + corners[k] * half
                    xs.append(float(p[0]))
                    ys.append(float(p[1]))
                    zs.append(float(p[2]))
                xs.append(None)
                ys.append(None)
                zs.append(None)
    return xs, ys, zs


def path_trace(ds: EpisodeDataset, episode: int, name: str, colour: str, width: float, size: float) -> go.Scatter3d:
    """An episode's tested point ``phi(s_t)``, ``t = 0 .. T``, as a 3-D line, markers red where ``s_t`` costs."""
    import plotly.graph_objects as go

    ag = ds.ag[episode].astype(np.float64)
    cost = np.concatenate([[0.0], ds.c[episode]])  # cost of s_t, t = 0..T
    return go.Scatter3d(
        x=ag[:, 0],
        y=ag[:, 1],
        z=ag[:, 2],
        mode="lines+markers",
        name=name,
        line={"color": colour, "width": width},
        marker={"size": size, "color": np.where(cost > 0, "#d62728", colour)},
    )


def cost_box_trace(ds: EpisodeDataset, episode: int) -> go.Scatter3d:
    """The paper's cost box around an episode's obstacle as amber edges (an untested axis drawn at the obstacle)."""
    import plotly.graph_objects as go

    spec = get_task(ds.task)
    box = CostBox.paper(spec)
    half = np.array([h if t else o for h, t, o in zip(box.half_width, spec.cost_axes, spec.obstacle_half, strict=True)])
    xs, ys, zs = box_lines(ds.obstacle[episode].astype(np.float64), half)
    return go.Scatter3d(x=xs, y=ys, z=zs, mode="lines", name="cost box", line={"color": "#e6a700", "width": 4})


def relabel_figure(ds: EpisodeDataset, demo: RelabelDemo) -> go.Figure:
    """3-D: the episode's achieved goals (red where they cost), the step, its original goal and the relabelled goals."""
    import plotly.graph_objects as go

    ag = ds.ag[demo.episode].astype(np.float64)
    fig = go.Figure()
    fig.add_trace(path_trace(ds, demo.episode, "achieved goal phi(s_t)", "#7f7f7f", 3, 2.5))
    s = ag[demo.step]
    fig.add_trace(
        go.Scatter3d(
            x=[s[0]],
            y=[s[1]],
            z=[s[2]],
            mode="markers",
            name=f"s_t, t = {demo.step}",
            marker={"size": 7, "color": "#2ca02c", "symbol": "diamond"},
        )
    )
    g = ds.g[demo.episode, demo.step].astype(np.float64)
    fig.add_trace(
        go.Scatter3d(
            x=[g[0]],
            y=[g[1]],
            z=[g[2]],
            mode="markers",
            name="original goal g",
            marker={"size": 8, "color": "#ff7f0e", "symbol": "x"},
        )
    )
    rg = demo.goals[demo.relabelled].astype(np.float64)
    if rg.size:
        fig.add_trace(
            go.Scatter3d(
                x=rg[:, 0],
                y=rg[:, 1],
                z=rg[:, 2],
                mode="markers",
                name=f"relabelled g' ({len(rg)} of {len(demo.goals)} draws)",
                marker={"size": 5, "color": "#1f77b4", "opacity": 0.7},
            )
        )
    fig.add_trace(cost_box_trace(ds, demo.episode))
    rule = "kept its goal: it ends in the cost box" if demo.unsafe_end else "ends safe"
    fig.update_layout(
        title=f"Eq. 6 on {ds.task} episode {demo.episode}, step {demo.step} ({rule})",
        scene={"aspectmode": "data", "xaxis_title": "x", "yaxis_title": "y", "zaxis_title": "z"},
        height=480,
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        legend={"x": 0, "y": 1},
    )
    return fig
