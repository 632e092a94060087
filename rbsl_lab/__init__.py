"""rbsl_lab: safe offline goal-conditioned RL (RbSL and its baselines) made visible.

Importing the package registers the four Fetch obstacle tasks with Gymnasium. It imports no
user interface (Textual, meshcat, ipywidgets) and no MuJoCo until an environment is made.
"""

from __future__ import annotations

from rbsl_lab import envs as envs

__version__ = "0.1.0"

__all__ = ["__version__", "envs"]
