"""What the notebooks compute and draw: every helper and widget callback, tested like the rest.

The notebooks in ``notebooks/`` hold prose, calls and exercises only; the logic is here.
Fast mode (``RBSL_LAB_FAST=1`` in the environment, :func:`fast_mode`) shrinks what a notebook
computes (episodes, grid sizes, batches) so each runs top to bottom in under two minutes on
two CPU cores. ipywidgets and plotly are imported inside the functions that need them.

Modules: ``assets`` (fast mode, the shipped datasets and agent), ``data_views`` (tour and
data: task table, dataset statistics, D_e / D_rec counts, shaping), ``relabel_views`` (eq. 6),
``weight_views`` (eq. 7, the advantage queue), ``cost_views`` (eq. 9's two forms, the Q_C map),
``switch_views`` (eq. 5 replayed on stored Q_C traces), ``widgets`` (``interact``).
"""

from rbsl_lab.teaching.assets import fast_mode, pick, shipped_agent_dir, task_data

__all__ = ["fast_mode", "pick", "shipped_agent_dir", "task_data"]
