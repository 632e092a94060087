"""Fast mode and the shipped objects the notebooks use (datasets, a small trained RbSL agent)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TypeVar

from rbsl_lab.data.catalog import shipped_datasets_dir
from rbsl_lab.data.dataset import EpisodeDataset, load

T = TypeVar("T")

AGENT_NAME = "rbsl_reach_0.1-0.9"


def fast_mode() -> bool:
    """Whether ``RBSL_LAB_FAST`` is set to something other than ``""``, ``0`` or ``false``."""
    return os.environ.get("RBSL_LAB_FAST", "").strip().lower() not in ("", "0", "false", "no")


def pick(full: T, fast: T) -> T:
    """``fast`` in fast mode, else ``full`` (sizes of what a notebook computes)."""
    return fast if fast_mode() else full


def shipped_agent_dir() -> Path:
    """The small RbSL run shipped for the notebooks (``notebooks/agents/rbsl_reach_0.1-0.9``).

    Rebuilt by ``bash scripts/make_notebook_agent.sh`` (a tiny-preset run on the shipped
    ReachObstacle data, mixture 0.1-0.9, seed 0, its checkpoint stripped to the agent).
    ``$RBSL_LAB_AGENT`` overrides the location.
    """
    env = os.environ.get("RBSL_LAB_AGENT")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "notebooks" / "agents" / AGENT_NAME


def task_data(task: str, directory: Path | None = None) -> tuple[EpisodeDataset, EpisodeDataset]:
    """The shipped expert and random datasets of a task (validated on load)."""
    d = directory or shipped_datasets_dir()
    return load(d / f"{task}_expert.npz"), load(d / f"{task}_random.npz")
