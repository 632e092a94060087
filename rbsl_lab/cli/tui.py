"""``rbsl-lab tui``: the terminal app (imported only when the command runs)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rbsl_lab.cli.common import bounded_int

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers

DESCRIPTION = """\
The terminal app: launch, watch and compare training runs. Every run is an 'rbsl-lab train'
process of its own that writes its run directory under --root; the app only reads those
directories, so runs go on when it quits and reopening it finds them again (also runs that
sweeps or other terminals started). It shows every run's status and progress, a run's live
curves with its limit line, config and log, the paper's Table I over the finished runs, and
the datasets; it evaluates a run at another limit and renders its 3-D rollout."""

KEYS = """\
main keys:
  n            new run or grid (a form checked as the command line checks it)
  enter        open the highlighted run: 1 curves, 2 config, 3 log; esc back
  c / r        cancel (asks first; SIGTERM, resumable) / resume the highlighted run
  e / v        on a run: evaluate at another limit l (kept in its evals/history) / 3-D page
  s / d        summary (Table I) / datasets
  / o O        filter by words / sort by the next column / reverse
  f1 or ?      every key and what the statuses mean;  ctrl+p  the command palette
  ctrl+q       quit (asks whether to keep or stop the runs this app started)"""


def _root(text: str) -> tuple[Path, str | None]:
    """The runs root, created if missing; returns it and a notice for the app, if it was created.

    Raises:
        InvalidOptionError: It is a file, or it cannot be created.
    """
    from rbsl_lab.errors import InvalidOptionError

    root = Path(text)
    if root.exists() and not root.is_dir():
        raise InvalidOptionError(f"--root {root}: not a directory")
    if root.is_dir():
        return root, None
    try:
        root.mkdir(parents=True)
    except FileExistsError:  # made meanwhile (or a dangling link): a directory is all it needs to be
        if not root.is_dir():
            raise InvalidOptionError(f"--root {root}: not a directory") from None
        return root, None
    except OSError as exc:
        raise InvalidOptionError(f"--root {root}: cannot be created ({exc.strerror or type(exc).__name__})") from None
    return root, f"{root.resolve()} did not exist: created it as the runs root"


def _cmd_tui(args: argparse.Namespace) -> int:
    from rbsl_lab.errors import InvalidOptionError

    if not (args.refresh > 0 and args.refresh < float("inf")):
        raise InvalidOptionError(f"--refresh must be > 0 seconds, got {args.refresh}")
    root, notice = _root(args.root)
    import importlib

    # rbsl_lab.tui is the checkout's tui/ folder, mapped into the package when installed
    run_app = importlib.import_module("rbsl_lab.tui").run_app
    code: int = run_app(
        root, args.refresh, args.workers, Path(args.data_dir) if args.data_dir else None, notice, args.cost_box
    )
    return code


def register(sub: Subparsers) -> None:
    """Add ``tui``."""
    tu = sub.add_parser(
        "tui",
        help="the terminal app: launch, watch and compare runs",
        description=DESCRIPTION,
        epilog=KEYS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    tu.add_argument(
        "--root", default="runs", help="folder holding the run directories, created if missing (default: ./runs)"
    )
    tu.add_argument(
        "--workers", type=bounded_int(1, 256), default=None, help="runs at once (default: the number of cores)"
    )
    tu.add_argument("--data-dir", default=None, help="dataset folder for new runs (default: the shipped datasets/)")
    tu.add_argument("--refresh", type=float, default=1.0, help="seconds between rescans of the root (default 1)")
    from rbsl_lab.cli.results import add_cost_box

    add_cost_box(tu)
    tu.set_defaults(func=_cmd_tui)
