"""Learning curves (the paper's Figure 3 form) and the success/cost trade-off across cells."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.viz.figures.colours import ALGO_COLOURS, rgba

if TYPE_CHECKING:
    import plotly.graph_objects as go

    from rbsl_lab.results import Cell
    from rbsl_lab.tradeoff import Point

#: The metrics of a learning curve's two panels (paper Figure 3).
CURVE_METRICS: tuple[tuple[str, str], ...] = (
    ("eval/discounted_return", "discounted return"),
    ("eval/cost_return", "cost return"),
)


@dataclass(frozen=True)
class CurveStats:
    """One algorithm's learning curve in one cell, over seeds.

    Attributes:
        label: Algorithm (and variant when not ``paper``).
        algo: Algorithm name.
        updates: Gradient updates at each evaluation ``(K,)``.
        seeds: Seeds aggregated.
        mean: Per metric of :data:`CURVE_METRICS`, the mean over seeds ``(K,)``.
        std: Per metric, the population std over seeds ``(K,)``.
        cost_limit: The runs' constraint limit ``l`` (violations per episode).
    """

    label: str
    algo: str
    updates: NDArray[np.float64]
    seeds: tuple[int, ...]
    mean: dict[str, NDArray[np.float64]]
    std: dict[str, NDArray[np.float64]]
    cost_limit: float


def curve_stats(run_dirs: Sequence[Path], cost_box: str = "paper") -> list[CurveStats]:
    """Learning curves of runs, grouped by identity, aggregated over seeds.

    Runs are grouped by :func:`rbsl_lab.algos.config.run_identity` (a second copy of a seed is
    left out); where one algorithm and variant has several identities, labels name the config.
    Only evaluation points every run of a group has (same ``updates``) are kept; the final
    evaluation is the last point. The cost panel is on ``cost_box`` (``nan`` where an
    evaluation predates the release-box figure).

    Args:
        run_dirs: Run directories of one cell (task and mixture).
        cost_box: ``paper`` or ``release``.
    """
    from rbsl_lab.algos.config import config_overrides, format_overrides, run_identity
    from rbsl_lab.results import cost_return, learning_curve
    from rbsl_lab.runs import read_config

    groups: dict[tuple[Any, ...], dict[int, tuple[float, dict[float, dict[str, Any]]]]] = {}
    names: dict[tuple[Any, ...], tuple[str, str, str]] = {}
    for d in sorted(run_dirs):
        cfg = read_config(d)
        points = {float(p["updates"]): p for p in learning_curve(d)}
        for p in points.values():
            p["eval/cost_return"] = cost_return(p, cost_box)
        key = run_identity(cfg)
        names[key] = (cfg.algo, cfg.variant, f"{cfg.preset} {format_overrides(config_overrides(cfg))}".strip())
        groups.setdefault(key, {}).setdefault(cfg.seed, (cfg.cost_limit, points))
    kinds: dict[tuple[str, str], int] = {}
    for algo, variant, _ in names.values():
        kinds[(algo, variant)] = kinds.get((algo, variant), 0) + 1
    out = []
    for key in sorted(groups, key=lambda k: names[k]):
        algo, variant, config = names[key]
        runs = [(seed, *groups[key][seed]) for seed in sorted(groups[key])]
        common = sorted(set.intersection(*(set(r[2]) for r in runs)))
        mean, std = {}, {}
        for metric, _ in CURVE_METRICS:
            values = np.array([[r[2][u][metric] for u in common] for r in runs], dtype=np.float64)
            values = values.reshape(len(runs), -1)
            mean[metric], std[metric] = values.mean(0), values.std(0)
        label = algo if variant == "paper" else f"{algo} ({variant})"
        if kinds[(algo, variant)] > 1:
            label += f" {config}"
        out.append(CurveStats(label, algo, np.array(common), tuple(r[0] for r in runs), mean, std, runs[0][1]))
    return out


def learning_curves(stats: list[CurveStats], title: str = "", cost_box: str = "paper") -> go.Figure:
    """Figure 3's form: discounted return and cost return per evaluation, mean and band over seeds.

    ``cost_box`` names the box of the cost panel (that of ``stats``).
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    titles = [name if key != "eval/cost_return" else f"{name} ({cost_box}'s box)" for key, name in CURVE_METRICS]
    fig = make_subplots(rows=1, cols=2, subplot_titles=titles)
    for s in stats:
        colour = ALGO_COLOURS.get(s.algo, "#444444")
        for col, (key, name) in enumerate(CURVE_METRICS, start=1):
            x, m, sd = s.updates, s.mean[key], s.std[key]
            fig.add_trace(
                go.Scatter(
                    x=np.concatenate([x, x[::-1]]),
                    y=np.concatenate([m + sd, (m - sd)[::-1]]),
                    mode="lines",
                    fill="toself",
                    fillcolor=rgba(colour, 0.18),
                    line={"width": 0},
                    hoverinfo="skip",
                    showlegend=False,
                    legendgroup=s.label,
                    name=f"{s.label} band",
                ),
                row=1,
                col=col,
            )
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=m,
                    mode="lines+markers",
                    line={"color": colour},
                    name=f"{s.label} ({len(s.seeds)} seed{'s' if len(s.seeds) != 1 else ''})",
                    legendgroup=s.label,
                    showlegend=col == 1,
                    customdata=sd,
                    hovertemplate=f"{name} %{{y:.3f}} +- %{{customdata:.3f}}<br>%{{x}} updates<extra>{s.label}</extra>",
                ),
                row=1,
                col=col,
            )
    if stats:
        fig.add_hline(
            y=stats[0].cost_limit,
            line={"dash": "dot", "color": "#555555"},
            annotation_text=f"limit l = {stats[0].cost_limit:g}",
            row=1,
            col=2,
        )
    fig.update_xaxes(title_text="gradient updates")
    fig.update_layout(title=title, template="plotly_white", width=1000, height=420)
    return fig


def tradeoff(cells: list[Cell], paper: bool = True) -> go.Figure:
    """Success rate against cost return, one point per algorithm and cell, a panel per task."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from rbsl_lab.results import PAPER_NAMES, TASK_TITLES, paper_table

    tasks = [t for t in TASK_TITLES if any(c.task == t for c in cells)]
    fig = make_subplots(rows=1, cols=max(len(tasks), 1), subplot_titles=[TASK_TITLES[t] for t in tasks])
    reference = paper_table() if paper else {}
    shown: set[str] = set()
    for col, task in enumerate(tasks, start=1):
        several_mixes = len({c.mix for c in cells if c.task == task}) > 1
        for c in (c for c in cells if c.task == task):
            colour = ALGO_COLOURS.get(c.algo, "#444444")
            name = PAPER_NAMES.get(c.algo, c.algo) + ("" if c.variant == "paper" else f" ({c.variant})")
            if len({x.config_label for x in cells if (x.algo, x.variant) == (c.algo, c.variant)}) > 1:
                name += f" {c.config_label}"
            label = f"{name}: our runs (filled)"
            fig.add_trace(
                go.Scatter(
                    x=[c.cost_mean],
                    y=[c.success_mean],
                    error_x={"type": "data", "array": [c.cost_std]},
                    error_y={"type": "data", "array": [c.success_std]},
                    mode="markers+text" if several_mixes else "markers",
                    text=[c.mix],
                    textposition="top center",
                    marker={"color": colour, "size": 11},
                    name=label,
                    legendgroup=name,
                    showlegend=label not in shown,
                    hovertemplate=(
                        f"{name} {c.mix}, {len(c.seeds)} seed(s)<br>success %{{y:.3f}}<br>cost return %{{x:.2f}}"
                        "<extra></extra>"
                    ),
                ),
                row=1,
                col=col,
            )
            shown.add(label)
            ref = reference.get((c.task, c.mix, c.algo))
            if ref is not None and c.variant == "paper":
                ref_label = f"{name}: the paper's Table I (open)"
                fig.add_trace(
                    go.Scatter(
                        x=[ref.cost],
                        y=[ref.success],
                        mode="markers",
                        marker={"color": colour, "size": 11, "symbol": "circle-open", "line": {"width": 2}},
                        name=ref_label,
                        legendgroup=name,
                        showlegend=ref_label not in shown,
                        hovertemplate=f"paper {name} {c.mix}<br>success %{{y:.3f}}<br>cost %{{x:.2f}}<extra></extra>",
                    ),
                    row=1,
                    col=col,
                )
                shown.add(ref_label)
    box = cells[0].box if cells else "paper"
    fig.update_xaxes(title_text=f"cost return (violating steps per episode, {box}'s box)")
    fig.update_yaxes(title_text="success rate", range=[-0.05, 1.05])
    mixes = sorted({c.mix for c in cells})
    fig.update_layout(
        title="success vs cost return (mean +- std over seeds; mixture " + ", ".join(mixes) + ")",
        template="plotly_white",
        width=max(600, 420 * len(tasks)),
        height=450,
        legend={
            "title": {
                "text": "colour: algorithm<br>filled: our runs<br>(mean ± std over seeds)<br>open: the paper's Table I"
            }
        },
    )
    return fig


def tradeoff_curves(points: list[Point], cost_box: str = "paper") -> go.Figure:
    """RbSL's success/cost curve over switching limits against the other algorithms, a panel per cell.

    Args:
        points: :func:`rbsl_lab.tradeoff.tradeoff_points` (means and population stds over seeds).
        cost_box: The box of the points' costs (named on the cost axis).

    Returns:
        One panel per (task, mixture): RbSL's limits joined by a line (each labelled ``l``),
        pi_g alone as a diamond, every other algorithm as a point with its seed spread.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from rbsl_lab.results import TASK_TITLES
    from rbsl_lab.tradeoff import is_pi_g, rbsl_curve

    cells = list(dict.fromkeys((p.task, p.mix) for p in points))
    fig = make_subplots(
        rows=1, cols=max(len(cells), 1), subplot_titles=[f"{TASK_TITLES.get(t, t)} {m}" for t, m in cells]
    )
    shown: set[str] = set()
    for col, (task, mix) in enumerate(cells, start=1):
        mine = [p for p in points if (p.task, p.mix) == (task, mix)]
        curve = rbsl_curve(points, task, mix)
        groups: list[tuple[str, list[Point], str, dict[str, Any]]] = []
        if curve:
            groups.append(("RbSL over limits l", curve, "lines+markers+text", {"size": 10}))
        for p in mine:
            if p.limit is not None:
                continue  # on the curve
            marker = {"size": 12, "symbol": "diamond"} if is_pi_g(p) else {"size": 11}
            groups.append((p.label, [p], "markers", marker))
        for name, pts, mode, marker in groups:
            colour = ALGO_COLOURS.get(pts[0].algo, "#444444")
            fig.add_trace(
                go.Scatter(
                    x=[p.cost for p in pts],
                    y=[p.success for p in pts],
                    error_x={"type": "data", "array": [p.cost_std for p in pts]},
                    error_y={"type": "data", "array": [p.success_std for p in pts]},
                    mode=mode,
                    text=[f"l={p.limit:g}" if p.limit is not None else "" for p in pts],
                    textposition="top right",
                    marker={"color": colour, **marker},
                    line={"color": colour},
                    name=name,
                    legendgroup=name,
                    showlegend=name not in shown,
                    hovertemplate=[
                        f"{p.label}, {p.seeds} seed(s)<br>success {p.success:.3f} ± {p.success_std:.3f}"
                        f"<br>cost return {p.cost:.2f} ± {p.cost_std:.2f}<extra></extra>"
                        for p in pts
                    ],
                ),
                row=1,
                col=col,
            )
            shown.add(name)
    fig.update_xaxes(title_text=f"cost return (violating steps per episode, {cost_box}'s box)")
    fig.update_yaxes(title_text="success rate", range=[-0.05, 1.05])
    fig.update_layout(
        title="RbSL over its limit l vs the others (final checkpoints, mean ± std)",
        template="plotly_white",
        width=max(620, 460 * len(cells)),
        height=480,
    )
    return fig
