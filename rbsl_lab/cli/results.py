"""``rbsl-lab table|curve``: results over finished runs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def _cmd_table(args: argparse.Namespace) -> int:
    from rbsl_lab.results import aggregate, collect, format_table
    from rbsl_lab.runs import RunDirError

    root = Path(args.root)
    if not root.is_dir():
        raise RunDirError(f"{root}: " + ("not a directory" if root.exists() else "no such directory"))
    rows = collect(root)
    if not rows:
        raise RunDirError(f"{root}: holds no finished run (no summary.json below it)")
    print(format_table(aggregate(rows, args.which), args.which))
    return 0


def _cmd_curve(args: argparse.Namespace) -> int:
    from rbsl_lab.results import format_curve, learning_curve

    blocks = [format_curve(Path(d), learning_curve(Path(d))) for d in args.run_dirs]
    print("\n\n".join(blocks))
    return 0


def register(sub: Subparsers) -> None:
    """Add ``table`` and ``curve``."""
    tb = sub.add_parser("table", help="Table I layout of the finished runs below a folder, beside the paper's")
    tb.add_argument("root", help="folder holding run directories")
    tb.add_argument("--which", choices=["final", "best"], default="final", help="final (default) or best evaluation")
    tb.set_defaults(func=_cmd_table)

    cv = sub.add_parser("curve", help="a run's learning curve: every periodic evaluation, then the final one")
    cv.add_argument("run_dirs", nargs="+", metavar="DIR", help="run directories")
    cv.set_defaults(func=_cmd_curve)
