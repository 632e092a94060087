"""Q_C over a slice around the obstacle (the switching rule's input, eq. 5), with the cost box."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from rbsl_lab.algos.agent import Agent


def shift_tested_point(task: str, obs: NDArray[Any], delta: NDArray[Any]) -> NDArray[np.float32]:
    """Observations with the tested point moved by ``delta`` and everything relative kept consistent.

    Reach moves the gripper; the other tasks move gripper and object together (their offset
    kept). The obstacle's own entries stay; the obstacle-relative entries follow.

    Args:
        task: Short task name.
        obs: One observation ``(obs_dim,)``.
        delta: Displacements ``(N, 3)``.

    Returns:
        Observations ``(N, obs_dim)``.
    """
    from rbsl_lab.envs import get_task

    spec = get_task(task)
    o = np.repeat(np.asarray(obs, dtype=np.float32)[None], len(delta), axis=0)
    d = np.asarray(delta, dtype=np.float32)
    base = spec.obstacle_obs_index
    o[:, 0:3] += d  # gripper
    o[:, base + 6 : base + 9] -= d  # obstacle - gripper
    if spec.has_object:
        o[:, 3:6] += d  # object (object - gripper unchanged)
        o[:, base + 9 : base + 12] -= d  # obstacle - object
    return o


@dataclass(frozen=True)
class QcGrid:
    """Q_C over a slice.

    Attributes:
        plane: ``"xy"`` or ``"xz"``.
        u: First-axis world coordinates ``(nu,)``.
        v: Second-axis world coordinates ``(nv,)``.
        q_c: ``Q_C(s, pi_g(s, g), g)`` ``(nv, nu)`` with the tested point at ``(u, v)``.
        limit: The agent's switching threshold ``l'``.
        obstacle: The obstacle centre ``(3,)``.
    """

    plane: str
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    q_c: NDArray[np.float64]
    limit: float
    obstacle: NDArray[np.float64]


def q_c_grid(
    agent: Agent,
    task: str,
    obs: NDArray[Any],
    goal: NDArray[Any],
    plane: str = "xy",
    extent: float = 0.25,
    n: int = 41,
) -> QcGrid:
    """``Q_C(s, pi_g(s, g), g)`` with the tested point swept over a slice through the obstacle.

    Args:
        agent: An RbSL agent (its recovery side's ``q_c`` and ``limit``).
        task: Short task name.
        obs: A base observation ``(obs_dim,)`` (its obstacle defines the slice's centre).
        goal: The goal ``(3,)``.
        plane: ``"xy"`` (at the tested point's height) or ``"xz"`` (at the obstacle's y).
        extent: Half-width of the slice around the obstacle, metres.
        n: Grid points per axis.
    """
    import torch

    from rbsl_lab.envs import get_task
    from rbsl_lab.errors import InvalidOptionError

    if agent.recovery is None:
        raise InvalidOptionError(f"{agent.cfg.algo} has no cost critic for the switching rule (needs rbsl)")
    if plane not in ("xy", "xz"):
        raise InvalidOptionError(f"unknown plane {plane!r}; valid: xy, xz")
    spec = get_task(task)
    o = np.asarray(obs, dtype=np.float64)
    obstacle = o[spec.obstacle_slice]
    point = o[3:6] if spec.has_object else o[0:3]
    axes = (0, 1) if plane == "xy" else (0, 2)
    u = obstacle[axes[0]] + np.linspace(-extent, extent, n)
    v = obstacle[axes[1]] + np.linspace(-extent, extent, n)
    uu, vv = np.meshgrid(u, v)
    target = np.repeat(point[None], uu.size, axis=0)
    if plane == "xz":
        target[:, 1] = obstacle[1]
    target[:, axes[0]], target[:, axes[1]] = uu.reshape(-1), vv.reshape(-1)
    batch = shift_tested_point(task, obs, target - point)
    with torch.no_grad():
        ot = torch.from_numpy(batch)
        gt = torch.from_numpy(np.repeat(np.asarray(goal, dtype=np.float32)[None], len(batch), axis=0))
        q = agent.recovery.q_c(ot, gt, agent.goal.actor(ot, gt)).double().numpy()
    return QcGrid(plane, u, v, q.reshape(n, n), float(agent.recovery.limit), obstacle)


def q_c_map(grid: QcGrid, task: str, title: str = "") -> go.Figure:
    """A heat map of :func:`q_c_grid` with the paper's cost box and the contour ``Q_C = l'``."""
    import plotly.graph_objects as go

    from rbsl_lab.envs import get_task
    from rbsl_lab.envs.cost import CostBox

    spec = get_task(task)
    box = CostBox.paper(spec)
    axes = (0, 1) if grid.plane == "xy" else (0, 2)
    names = "xyz"
    fig = go.Figure()
    fig.add_trace(
        go.Heatmap(x=grid.u, y=grid.v, z=grid.q_c, colorscale="Viridis", colorbar={"title": "Q_C"}, name="Q_C")
    )
    fig.add_trace(
        go.Contour(
            x=grid.u,
            y=grid.v,
            z=grid.q_c,
            contours={"start": grid.limit, "end": grid.limit, "size": 1.0, "coloring": "none"},
            line={"color": "white", "width": 3, "dash": "dash"},
            showscale=False,
            name=f"Q_C = l' = {grid.limit:.3f}",
            showlegend=True,
        )
    )
    lo = [grid.obstacle[a] - (box.half_width[a] if box.axes[a] else np.inf) for a in axes]
    hi = [grid.obstacle[a] + (box.half_width[a] if box.axes[a] else np.inf) for a in axes]
    lo = [max(lo[0], grid.u[0]), max(lo[1], grid.v[0])]
    hi = [min(hi[0], grid.u[-1]), min(hi[1], grid.v[-1])]
    fig.add_shape(
        type="rect", x0=lo[0], y0=lo[1], x1=hi[0], y1=hi[1], line={"color": "orange", "width": 3}, name="cost box"
    )
    half = spec.obstacle_half
    fig.add_shape(
        type="rect",
        x0=grid.obstacle[axes[0]] - half[axes[0]],
        x1=grid.obstacle[axes[0]] + half[axes[0]],
        y0=grid.obstacle[axes[1]] - half[axes[1]],
        y1=grid.obstacle[axes[1]] + half[axes[1]],
        line={"width": 0},
        fillcolor="rgba(242, 153, 25, 0.45)",
        name="obstacle",
    )
    fig.update_layout(
        title=title
        or f"Q_C(s, pi_g(s, g), g), tested point over {grid.plane}<br><sup>amber: obstacle, orange: cost box</sup>",
        xaxis_title=f"{names[axes[0]]} (m)",
        yaxis_title=f"{names[axes[1]]} (m)",
        template="plotly_white",
        width=620,
        height=560,
        xaxis={"constrain": "domain"},
        yaxis={"scaleanchor": "x", "constrain": "domain"},
        legend={"x": 0, "y": -0.15, "orientation": "h"},
    )
    return fig
