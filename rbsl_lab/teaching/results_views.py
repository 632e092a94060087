"""Notebook 08: Table I and the trade-off plot from the runs shipped with the notebooks."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from rbsl_lab.results import Cell, aggregate, collect, format_table
from rbsl_lab.teaching.assets import shipped_agent_dir

if TYPE_CHECKING:
    import plotly.graph_objects as go


#: The README's published study that notebook 08 shows first (``bash scripts/readme_results.sh``).
PUBLISHED_STUDY = Path(__file__).resolve().parents[2] / "results" / "readme" / "reach"


def shipped_results_dirs() -> list[Path]:
    """Where notebook 08's finished runs are.

    The README's published ReachObstacle 0.1-0.9 study (``results/readme/reach``: all five
    algorithms, 3 seeds) where the checkout has it; else the runs shipped with the notebooks
    (``notebooks/results``, rebuilt by ``bash scripts/make_notebook_results.sh``, and the shipped
    agent's folder).
    """
    if PUBLISHED_STUDY.is_dir():
        return [PUBLISHED_STUDY]
    agent = shipped_agent_dir()
    return [agent.parent.parent / "results", agent.parent]


def shipped_runs() -> list[dict[str, Any]]:
    """The ``summary.json`` of every run notebook 08 shows (see :func:`shipped_results_dirs`)."""
    rows: list[dict[str, Any]] = []
    for root in shipped_results_dirs():
        if root.is_dir():
            rows.extend(collect(root))
    return rows


def results_view(which: str = "final") -> go.Figure:
    """Print Table I (ours beside the paper's) and return the trade-off plot (notebook 08's widget callback)."""
    from rbsl_lab.viz.figures import tradeoff

    cells: list[Cell] = aggregate(shipped_runs(), which)
    print(format_table(cells, which))
    fig = tradeoff(cells)
    fig.update_layout(title=f"success vs cost return ({which} evaluation); open markers: the paper's Table I")
    return fig
