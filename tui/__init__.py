"""``rbsl-lab tui``: a Textual app to launch, watch and compare training runs.

Lives in the checkout's top-level ``tui/`` folder and installs as ``rbsl_lab.tui`` (setup.py
maps it). The core library never imports it; ``rbsl-lab tui`` does, lazily.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["run_app"]


def run_app(
    root: Path,
    refresh_interval: float = 1.0,
    limit: int | None = None,
    data_dir: Path | None = None,
    cost_box: str = "paper",
) -> None:
    """Run the app on ``root`` until the user quits (``cost_box``: the summary's first box)."""
    from .app import RbslApp

    RbslApp(root, refresh_interval, limit, data_dir, freeze_gc=True, cost_box=cost_box).run()
