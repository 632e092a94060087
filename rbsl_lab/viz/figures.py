"""plotly figures of runs, datasets and agents, returned as figure objects.

* :func:`learning_curves`: the form of the paper's Figure 3: discounted return and cost return
  per evaluation against gradient updates, mean and a +-1 std band over seeds per algorithm,
  the cost limit ``l`` as a dotted line;
* :func:`tradeoff`: success against cost return for every algorithm of every cell (mean +- std
  over seeds), the paper's Table I numbers beside ours as open markers;
* :func:`weight_histograms`: the factors of WGCSL's weight (eq. 7) on a batch;
* :func:`q_c_map`: ``Q_C(s, pi_g(s, g), g)`` over an xy or xz slice around the obstacle, with
  the cost box and the contour of the switching threshold ``l'`` (eq. 5);
* :func:`switching_timeline`: one episode's Q_C per step, the threshold, which policy acted and
  the steps that cost.

The numbers behind each figure come from a pure function beside it (:func:`curve_stats`,
:func:`weight_factors`, :func:`q_c_grid`), so tests compare them with the run's metrics.
:func:`write_figure` writes HTML (offline: plotly's JS inlined or beside the file) and a PNG
where kaleido finds a headless Chromium.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.viz.animation import COST_COLOUR, GOAL_COLOUR, RECOVERY_COLOUR

if TYPE_CHECKING:
    import plotly.graph_objects as go
    from torch import Tensor

    from rbsl_lab.algos.agent import Agent
    from rbsl_lab.algos.batch import Batch
    from rbsl_lab.results import Cell
    from rbsl_lab.viz.episodes import Episode

#: One colour per algorithm, the same in every figure.
ALGO_COLOURS: dict[str, str] = {
    "rbsl": "#d62728",
    "wgcsl": "#1f77b4",
    "gcsl": "#2ca02c",
    "gofar": "#9467bd",
    "amlag": "#ff7f0e",
}

#: The metrics of a learning curve's two panels (paper Figure 3).
CURVE_METRICS: tuple[tuple[str, str], ...] = (
    ("eval/discounted_return", "discounted return"),
    ("eval/cost_return", "cost return"),
)


def _rgb(c: tuple[float, float, float]) -> str:
    return "rgb({}, {}, {})".format(*(round(x * 255) for x in c))


def _rgba(hex_colour: str, alpha: float) -> str:
    h = hex_colour.lstrip("#")
    r, g, b = (int(h[i : i + 2], 16) for i in (0, 2, 4))
    return f"rgba({r}, {g}, {b}, {alpha})"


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


def curve_stats(run_dirs: Sequence[Path]) -> list[CurveStats]:
    """Learning curves of runs, grouped by algorithm and variant, aggregated over seeds.

    Only evaluation points every run of a group has (same ``updates``) are kept; the final
    evaluation is the last point.

    Args:
        run_dirs: Run directories of one cell (task and mixture).
    """
    from rbsl_lab.results import learning_curve
    from rbsl_lab.runs import read_config

    groups: dict[tuple[str, str], list[tuple[int, float, dict[float, dict[str, Any]]]]] = {}
    for d in run_dirs:
        cfg = read_config(d)
        points = {float(p["updates"]): p for p in learning_curve(d)}
        groups.setdefault((cfg.algo, cfg.variant), []).append((cfg.seed, cfg.cost_limit, points))
    out = []
    for (algo, variant), runs in sorted(groups.items()):
        common = sorted(set.intersection(*(set(r[2]) for r in runs)))
        mean, std = {}, {}
        for key, _ in CURVE_METRICS:
            values = np.array([[r[2][u][key] for u in common] for r in runs], dtype=np.float64).reshape(len(runs), -1)
            mean[key], std[key] = values.mean(0), values.std(0)
        label = algo if variant == "paper" else f"{algo} ({variant})"
        out.append(CurveStats(label, algo, np.array(common), tuple(sorted(r[0] for r in runs)), mean, std, runs[0][1]))
    return out


def learning_curves(stats: list[CurveStats], title: str = "") -> go.Figure:
    """Figure 3's form: discounted return and cost return per evaluation, mean and band over seeds."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    fig = make_subplots(rows=1, cols=2, subplot_titles=[name for _, name in CURVE_METRICS])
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
                    fillcolor=_rgba(colour, 0.18),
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

    from rbsl_lab.results import TASK_TITLES, paper_table

    tasks = [t for t in TASK_TITLES if any(c.task == t for c in cells)]
    fig = make_subplots(rows=1, cols=max(len(tasks), 1), subplot_titles=[TASK_TITLES[t] for t in tasks])
    reference = paper_table() if paper else {}
    shown: set[str] = set()
    for col, task in enumerate(tasks, start=1):
        several_mixes = len({c.mix for c in cells if c.task == task}) > 1
        for c in (c for c in cells if c.task == task):
            colour = ALGO_COLOURS.get(c.algo, "#444444")
            label = c.algo if c.variant == "paper" else f"{c.algo} ({c.variant})"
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
                    legendgroup=label,
                    showlegend=label not in shown,
                    hovertemplate=(
                        f"{label} {c.mix}, {len(c.seeds)} seed(s)<br>success %{{y:.3f}}<br>cost return %{{x:.2f}}"
                        "<extra></extra>"
                    ),
                ),
                row=1,
                col=col,
            )
            shown.add(label)
            ref = reference.get((c.task, c.mix, c.algo))
            if ref is not None:
                fig.add_trace(
                    go.Scatter(
                        x=[ref.cost],
                        y=[ref.success],
                        mode="markers",
                        marker={"color": colour, "size": 11, "symbol": "circle-open"},
                        name="paper's Table I (open)",
                        legendgroup="paper",
                        showlegend="paper" not in shown,
                        hovertemplate=f"paper {label} {c.mix}<br>success %{{y:.3f}}<br>cost %{{x:.2f}}<extra></extra>",
                    ),
                    row=1,
                    col=col,
                )
                shown.add("paper")
    fig.update_xaxes(title_text="cost return (violating steps per episode)")
    fig.update_yaxes(title_text="success rate", range=[-0.05, 1.05])
    mixes = sorted({c.mix for c in cells})
    fig.update_layout(
        title="success vs cost return (mean +- std over seeds; mixture " + ", ".join(mixes) + ")",
        template="plotly_white",
        width=max(600, 420 * len(tasks)),
        height=450,
    )
    return fig


def weight_factors(agent: Agent, batch: Batch) -> dict[str, NDArray[np.float64]]:
    """The factors of WGCSL's weight (eq. 7) on a batch, as the goal policy's update forms them.

    ``gamma^(t' - t)`` (relabelling offset), ``clip(exp(A), 0, adv_clip)`` and ``eps(A)``
    (1 above the advantage threshold A_hat, else ``eps``; all 1 when ``use_eps`` is off), and
    their product ``w``. The threshold is the agent's queue's current one.

    Args:
        agent: A WGCSL or RbSL agent (a goal critic is needed).
        batch: A relabelled batch.

    Returns:
        Each factor ``(B,)`` by name, plus ``"A"`` (the advantages) and ``"w"``.
    """
    import torch

    from rbsl_lab.algos.goal_policy import GoalPolicy
    from rbsl_lab.algos.weights import advantage

    goal = agent.goal
    if not isinstance(goal, GoalPolicy) or not goal.uses_critic:
        from rbsl_lab.errors import InvalidOptionError

        raise InvalidOptionError(f"{agent.cfg.algo} has no WGCSL weights (needs wgcsl or rbsl)")
    cfg = agent.cfg
    with torch.no_grad():
        v_next = goal.critic_target(batch.o2, batch.g, goal.actor_target(batch.o2, batch.g))
        q_pi = goal.critic(batch.o, batch.g, goal.actor(batch.o, batch.g))
        adv: Tensor = advantage(batch.r, v_next, q_pi, cfg.gamma)
    threshold = goal.queue.threshold()
    a = adv.double().numpy()
    discount = cfg.gamma ** batch.offset.double().numpy()
    exp_a = np.clip(np.exp(a), 0.0, cfg.adv_clip)
    eps = np.where(a > threshold, 1.0, cfg.eps) if cfg.use_eps else np.ones_like(a)
    return {"A": a, "gamma^(t'-t)": discount, "clip(exp(A))": exp_a, "eps(A)": eps, "w": discount * exp_a * eps}


def weight_histograms(
    factors: dict[str, NDArray[np.float64]], title: str = "WGCSL weight factors (eq. 7)"
) -> go.Figure:
    """One histogram per factor of :func:`weight_factors` (the advantage left out)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    names = [k for k in factors if k != "A"]
    fig = make_subplots(rows=1, cols=len(names), subplot_titles=names)
    for col, name in enumerate(names, start=1):
        fig.add_trace(go.Histogram(x=factors[name], nbinsx=40, name=name, showlegend=False), row=1, col=col)
    fig.update_yaxes(title_text="samples", col=1)
    fig.update_layout(title=title, template="plotly_white", width=300 * len(names), height=350, bargap=0.02)
    return fig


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
                x=t[mask], y=episode.q_c[mask], mode="markers", marker={"color": _rgb(colour), "size": 8}, name=name
            )
        )
    cost = episode.cost > 0.5
    fig.add_trace(
        go.Scatter(
            x=t[cost],
            y=np.zeros(int(cost.sum())),
            mode="markers",
            marker={"color": _rgb(COST_COLOUR), "symbol": "x", "size": 10},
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


def write_figure(fig: go.Figure, out: Path, plotlyjs: str | bool = True, png: bool = True) -> list[Path]:
    """Write ``out`` (``.html``) and, where kaleido finds a Chromium, ``out`` with ``.png``.

    Args:
        fig: The figure.
        out: The HTML path.
        plotlyjs: plotly's ``include_plotlyjs``: ``True`` inlines it (offline, ~4.7 MB),
            ``"directory"`` writes one ``plotly.min.js`` beside the files (offline, shared).
        png: Also try a PNG.

    Returns:
        The files written.
    """
    from rbsl_lab.viz.export import atomic_write as atomic_write_bytes

    atomic_write_bytes(out, fig.to_html(include_plotlyjs=plotlyjs, full_html=True).encode("utf-8"))
    if plotlyjs == "directory" and not (out.parent / "plotly.min.js").exists():
        from plotly.offline import get_plotlyjs

        atomic_write_bytes(out.parent / "plotly.min.js", get_plotlyjs().encode("utf-8"))
    written = [out]
    if png and png_available():
        path = out.with_suffix(".png")
        atomic_write_bytes(path, fig.to_image(format="png"))
        written.append(path)
    return written


def png_available() -> bool:
    """Whether PNG export can run: kaleido importable and a Chromium for it to drive."""
    import os
    import shutil

    try:
        import kaleido  # noqa: F401
    except ImportError:
        return False
    if os.environ.get("BROWSER_PATH"):
        return True
    for name in ("chromium", "chromium-headless-shell", "google-chrome", "chrome"):
        found = shutil.which(name)
        if found:
            os.environ["BROWSER_PATH"] = found
            return True
    return False


def plot_runs(root: Path, out: Path, which: str = "final", png: bool = True) -> list[Path]:
    """Learning curves of every cell below ``root`` and the trade-off plot of all cells, into ``out``.

    Writes ``curves_<task>_<mix>.html`` per (task, mixture) cell and ``tradeoff.html``, sharing
    one ``plotly.min.js`` beside them (offline), plus PNGs where :func:`png_available`.

    Args:
        root: A folder holding finished run directories (``summary.json``), e.g. a sweep's.
        out: The output folder (created).
        which: ``"final"`` or ``"best"`` evaluation for the trade-off plot.
        png: Also write PNGs where possible.

    Returns:
        The files written.

    Raises:
        RunDirError: ``root`` is missing or holds no finished run.
    """
    from rbsl_lab.results import aggregate, collect
    from rbsl_lab.runs import RunDirError

    if not root.is_dir():
        raise RunDirError(f"{root}: no such directory")
    rows = collect(root)
    if not rows:
        raise RunDirError(f"{root}: holds no finished run (no summary.json below it)")
    out.mkdir(parents=True, exist_ok=True)
    cells: dict[tuple[str, str], list[Path]] = {}
    for r in rows:
        cells.setdefault((r["task"], r["mix"]), []).append(Path(r["run_dir"]))
    written: list[Path] = []
    for (task, mix), dirs in sorted(cells.items()):
        fig = learning_curves(curve_stats(dirs), title=f"{task} {mix}: learning curves (mean +- std over seeds)")
        written += write_figure(fig, out / f"curves_{task}_{mix}.html", plotlyjs="directory", png=png)
    written += write_figure(tradeoff(aggregate(rows, which)), out / "tradeoff.html", plotlyjs="directory", png=png)
    return written


def run_agent(run_dir: Path, which: str = "latest") -> Agent:
    """A run's agent with its advantage queue restored (for :func:`weight_factors`' threshold A_hat).

    :func:`rbsl_lab.train.load_agent` restores the networks only; the queue lives in the
    checkpoint's extra state (``latest.pt``; the ``best`` checkpoint has none, so its threshold
    is the queue's empty value, -inf).
    """
    from rbsl_lab.runs import load_checkpoint
    from rbsl_lab.train import load_agent

    _, agent, _ = load_agent(run_dir, which)
    if which == "latest":
        extra = load_checkpoint(run_dir / "checkpoints" / "latest.pt").get("extra", {})
        if extra:
            agent.goal.load_extra_state(extra)
    return agent


def start_observation(task: str, seed: int) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The first observation ``(obs_dim,)`` and goal ``(3,)`` of the episode that ``seed`` resets to.

    Evaluation episodes store their reset seed (``seed``), so this gives their start state.
    """
    from rbsl_lab.envs import make

    env = make(task)
    obs, _ = env.reset(seed=int(seed))
    env.close()
    return obs["observation"].astype(np.float32), obs["desired_goal"].astype(np.float32)
