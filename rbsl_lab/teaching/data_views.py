"""Tables and figures of notebooks 00 (tour) and 01 (data): tasks, datasets, D_e / D_rec, eq. 12."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.data.dataset import GAMMA, EpisodeDataset
from rbsl_lab.data.mixtures import PAPER_MIXTURES, mix
from rbsl_lab.data.recovery import discounted_sum, expert_mask, recovery_mask, shape_costs
from rbsl_lab.envs.cost import CostBox
from rbsl_lab.envs.tasks import TASKS

if TYPE_CHECKING:
    import plotly.graph_objects as go


def task_table() -> list[dict[str, Any]]:
    """One row per task: its id, observation size, tested point and the paper's cost box half-widths."""
    rows = []
    for spec in TASKS.values():
        box = CostBox.paper(spec)
        half = [f"{h:.3f}" if tested else "-" for h, tested in zip(box.half_width, spec.cost_axes, strict=True)]
        rows.append(
            {
                "task": spec.name,
                "env id": spec.env_id,
                "obs": spec.obs_dim,
                "tested point": "block/puck" if spec.has_object else "gripper",
                "cost box half-widths x y z (m)": " ".join(half),
            }
        )
    return rows


def dataset_stats_arrays(r: NDArray[Any], c: NDArray[Any], gamma: float = GAMMA) -> dict[str, Any]:
    """Episodes, success rate (last state), share of episodes with cost, mean cost return of ``(N, T)`` arrays."""
    return {
        "episodes": int(r.shape[0]),
        "success": float(np.mean(r[:, -1] > 0)),
        "episodes with cost": float(np.mean(c.sum(axis=1) > 0)),
        "cost return (undiscounted)": float(c.sum(axis=1).mean()),
        "discounted return": float(discounted_sum(r, gamma).mean()),
    }


def dataset_stats(ds: EpisodeDataset, gamma: float = GAMMA) -> dict[str, Any]:
    """:func:`dataset_stats_arrays` of a dataset."""
    return dataset_stats_arrays(ds.r, ds.c, gamma)


def mixture_filter_table(
    expert: EpisodeDataset, random: EpisodeDataset, mixtures: tuple[str, ...] = PAPER_MIXTURES
) -> list[dict[str, Any]]:
    """Per mixture: episodes, ``|D_e|``, ``|D_rec|`` (paper and release filters), cost steps before/after eq. 12."""
    rows = []
    for m in mixtures:
        ds = mix(expert, random, m)
        paper = recovery_mask(ds.r, ds.c, ds.source, ds.task, "paper")
        release = recovery_mask(ds.r, ds.c, ds.source, ds.task, "release")
        rec_c = ds.c[paper]
        rows.append(
            {
                "mixture": m,
                "episodes": int(ds.r.shape[0]),
                "expert": int(np.sum(ds.source == 0)),
                "|D_e| (R > 0)": int(expert_mask(ds.r).sum()),
                "|D_rec| paper (R > 0, C > 0)": int(paper.sum()),
                "|D_rec| release": int(release.sum()),
                "cost steps in D_rec": int(rec_c.sum()),
                "after eq. 12": int(shape_costs(rec_c).sum()) if rec_c.size else 0,
            }
        )
    return rows


def first_costly_success(ds: EpisodeDataset, min_cost_steps: int = 1) -> int:
    """The first episode in D_rec (R > 0 and C > 0) with at least ``min_cost_steps`` cost steps (-1 if none)."""
    mask = recovery_mask(ds.r, ds.c, ds.source, ds.task, "paper") & (ds.c.sum(axis=1) >= min_cost_steps)
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else -1


def shaping_figure(c: NDArray[Any], title: str = "") -> go.Figure:
    """One episode's costs ``c_t`` and shaped costs ``c'_t`` (eq. 12) per step, ``c`` ``(T,)``."""
    import plotly.graph_objects as go

    c = np.asarray(c, dtype=np.float32)
    shaped = shape_costs(c[None])[0]
    t = np.arange(c.shape[0])
    fig = go.Figure()
    fig.add_trace(go.Bar(x=t, y=c, name="c_t (stored)", marker_color="#d62728"))
    fig.add_trace(go.Bar(x=t, y=shaped, name="c'_t (eq. 12)", marker_color="#1f77b4"))
    zeroed = t[(c == 1) & (shaped == 0)]
    fig.add_trace(
        go.Scatter(
            x=zeroed,
            y=np.full(zeroed.shape, 1.08),
            mode="markers",
            name="zeroed by eq. 12",
            marker={"symbol": "triangle-down", "size": 11, "color": "black"},
        )
    )
    fig.update_layout(
        title=title or "Cost shaping (eq. 12): the last cost step before a safe one becomes 0",
        xaxis_title="step t",
        yaxis_title="cost",
        barmode="group",
        template="plotly_white",
        height=320,
        yaxis={"range": [0, 1.2]},
    )
    return fig


def format_rows(rows: list[dict[str, Any]]) -> str:
    """Rows of dicts as an aligned plain-text table (floats with 3 decimals)."""
    if not rows:
        return "(no rows)"
    keys = list(rows[0])

    def text(v: Any) -> str:
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    widths = {k: max(len(k), *(len(text(r[k])) for r in rows)) for k in keys}
    lines = ["  ".join(k.ljust(widths[k]) for k in keys)]
    lines.extend("  ".join(text(r[k]).ljust(widths[k]) for k in keys) for r in rows)
    return "\n".join(lines)


def tour_view(task: str, policy: str, episode: int) -> Any:
    """A shipped dataset's episode replayed in MuJoCo and shown in 3-D (meshcat, inline)."""
    from rbsl_lab.data.catalog import shipped_datasets_dir
    from rbsl_lab.viz.episodes import dataset_episodes
    from rbsl_lab.viz.export import show

    return show(dataset_episodes(shipped_datasets_dir() / f"{task}_{policy}.npz", [episode]), height=420)


def path_figure(ds: EpisodeDataset, episode: int, title: str = "") -> go.Figure:
    """3-D plotly view of one stored episode: the tested point's path (red where it costs), goal, cost box.

    Drawn from the stored arrays alone (no replay), so it is cheap enough for a widget.
    """
    import plotly.graph_objects as go

    from rbsl_lab.teaching.relabel_views import cost_box_trace, path_trace

    ag = ds.ag[episode].astype(np.float64)
    g = ds.g[episode, 0].astype(np.float64)
    fig = go.Figure()
    fig.add_trace(path_trace(ds, episode, "tested point, s_0 .. s_T", "#1f77b4", 4, 3))
    fig.add_trace(
        go.Scatter3d(
            x=[ag[0, 0]],
            y=[ag[0, 1]],
            z=[ag[0, 2]],
            mode="markers",
            name="start",
            marker={"size": 6, "color": "#2ca02c", "symbol": "diamond"},
        )
    )
    fig.add_trace(
        go.Scatter3d(x=[g[0]], y=[g[1]], z=[g[2]], mode="markers", name="goal", marker={"size": 7, "color": "#d62728"})
    )
    fig.add_trace(cost_box_trace(ds, episode))
    outcome = "success" if ds.r[episode, -1] > 0 else "no success"
    fig.update_layout(
        title=title or f"{ds.task} episode {episode}: {outcome}, {int(ds.c[episode].sum())} cost step(s) (red)",
        scene={"aspectmode": "data"},
        height=460,
        margin={"l": 0, "r": 0, "t": 40, "b": 0},
        legend={"x": 0, "y": 1},
    )
    return fig


def tour_path(task: str, policy: str, episode: int) -> go.Figure:
    """The tour's widget callback: :func:`path_figure` of a shipped dataset's episode."""
    from rbsl_lab.teaching.assets import task_data

    expert, random = task_data(task)
    return path_figure(expert if policy == "expert" else random, episode)
