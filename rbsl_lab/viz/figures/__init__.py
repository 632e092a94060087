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
where kaleido finds a headless Chromium; :func:`plot_runs` is ``rbsl-lab plot``.

Modules: ``curves`` (learning curves, trade-off), ``weights``, ``cost_map`` (Q_C slices),
``timeline``, ``sources`` (a run's agent, an episode's start state), ``output`` (files),
``colours``.
"""

from rbsl_lab.viz.figures.colours import ALGO_COLOURS
from rbsl_lab.viz.figures.cost_map import QcGrid, q_c_grid, q_c_map, shift_tested_point
from rbsl_lab.viz.figures.curves import CURVE_METRICS, CurveStats, curve_stats, learning_curves, tradeoff
from rbsl_lab.viz.figures.output import plot_runs, png_available, write_figure
from rbsl_lab.viz.figures.sources import run_agent, start_observation
from rbsl_lab.viz.figures.timeline import switching_timeline
from rbsl_lab.viz.figures.weights import weight_factors, weight_histograms

__all__ = [
    "ALGO_COLOURS",
    "CURVE_METRICS",
    "CurveStats",
    "QcGrid",
    "curve_stats",
    "learning_curves",
    "plot_runs",
    "png_available",
    "q_c_grid",
    "q_c_map",
    "run_agent",
    "shift_tested_point",
    "start_observation",
    "switching_timeline",
    "tradeoff",
    "weight_factors",
    "weight_histograms",
    "write_figure",
]
