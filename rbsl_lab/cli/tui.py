"""``rbsl-lab tui``: the terminal app (imported only when the command runs)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rbsl_lab.cli.common import bounded_int

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def _cmd_tui(args: argparse.Namespace) -> int:
    from rbsl_lab.errors import InvalidOptionError

    root = Path(args.root)
    if root.exists() and not root.is_dir():
        raise InvalidOptionError(f"--root {root}: not a directory")
    if not (args.refresh > 0 and args.refresh < float("inf")):
        raise InvalidOptionError(f"--refresh must be > 0 seconds, got {args.refresh}")
    import importlib

    # rbsl_lab.tui is the checkout's tui/ folder, mapped into the package when installed
    run_app = importlib.import_module("rbsl_lab.tui").run_app
    run_app(root, args.refresh, args.workers, Path(args.data_dir) if args.data_dir else None, args.cost_box)
    return 0


def register(sub: Subparsers) -> None:
    """Add ``tui``."""
    tu = sub.add_parser("tui", help="the terminal app: launch, watch and compare runs")
    tu.add_argument("--root", default="runs", help="folder holding the run directories (default: ./runs)")
    tu.add_argument(
        "--workers", type=bounded_int(1, 256), default=None, help="runs at once (default: the number of cores)"
    )
    tu.add_argument("--data-dir", default=None, help="dataset folder for new runs (default: the shipped datasets/)")
    tu.add_argument("--refresh", type=float, default=1.0, help="seconds between rescans of the root (default 1)")
    from rbsl_lab.cli.results import add_cost_box

    add_cost_box(tu)
    tu.set_defaults(func=_cmd_tui)
