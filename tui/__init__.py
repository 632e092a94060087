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
    notice: str | None = None,
    cost_box: str = "paper",
) -> int:
    """Run the app on ``root`` until the user quits; returns the exit status (1: the app failed).

    Args:
        root: The runs root (an existing directory).
        refresh_interval: Seconds between rescans.
        limit: Runs at once (default: the cores).
        data_dir: ``--data-dir`` for new runs.
        notice: A line to show once the app is up (the root was created, say).
        cost_box: The summary's first cost box (``paper`` or ``release``).
    """
    from .app import RbslApp

    app = RbslApp(root, refresh_interval, limit, data_dir, freeze_gc=True, notice=notice, cost_box=cost_box)
    app.run()
    return app.return_code or 0
