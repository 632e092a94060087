"""The ``rbsl-lab`` command line: one entry point, one module per command group.

Each module here (``tasks``, ``datasets``, ``training``, ``results``, ...) defines a
``register(sub)`` that adds its subcommands; the commands' logic lives in the library and the
modules only parse, call and print. Bad input (an unknown task, a bad flag, a malformed file)
prints one line, ``rbsl-lab: error: ...``, and exits with code 2; nothing on disk is touched.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rbsl_lab.cli import datasets, deploy, exercises, results, tasks, training, tui, viz
from rbsl_lab.cli.common import EXIT_USAGE, Parser
from rbsl_lab.errors import RbslError
from rbsl_lab.run_state import RunCancelled

__all__ = ["EXIT_USAGE", "build_parser", "main"]

# The order of the subcommands in ``rbsl-lab --help``.
_GROUPS = (
    tasks.register,
    datasets.register,
    training.register,
    results.register,
    viz.register,
    deploy.register,
    exercises.register,
    tui.register,
)


def build_parser() -> argparse.ArgumentParser:
    """The full ``rbsl-lab`` parser (exposed for tests and documentation)."""
    parser = Parser(prog="rbsl-lab", description="Safe offline goal-conditioned RL (RbSL) made visible.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for register in _GROUPS:
        register(sub)
    return parser


def _one_line(text: str) -> str:
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    return " ".join(lines) if lines else "(no message)"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (also used by ``sys.exit``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except RbslError as exc:
        print(f"rbsl-lab: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_USAGE
    except MemoryError:
        print("rbsl-lab: error: out of memory (the sizes asked for do not fit this machine)", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # a path the file system refuses (permissions, a full disk, a file in the way)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rbsl-lab: error: {where}{exc.strerror or _one_line(str(exc))}", file=sys.stderr)
        return EXIT_USAGE
    except RunCancelled:
        print("rbsl-lab: cancelled (SIGTERM); the run can be resumed with --resume", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("rbsl-lab: interrupted", file=sys.stderr)
        return 130
    return code
