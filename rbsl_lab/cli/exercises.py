"""``rbsl-lab exercises list|export|grade``: the classroom exercises for instructors."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def _cmd_list(args: argparse.Namespace) -> int:
    from rbsl_lab.exercises import EXERCISES

    for ex in EXERCISES.values():
        print(f"{ex.notebook:16s} {ex.name:22s} {ex.summary}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from rbsl_lab.exercises.notebooks import export_student, notebooks_dir

    source = Path(args.notebooks) if args.notebooks else notebooks_dir()
    written = export_student(source, Path(args.student), force=args.force)
    print(f"wrote {len(written)} student notebooks (solutions cut, outputs cleared) to {args.student}")
    return 0


def _cmd_grade(args: argparse.Namespace) -> int:
    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.exercises.grading import format_csv, format_json, format_table, grade

    if args.timeout <= 0:
        raise InvalidOptionError(f"--timeout must be positive, got {args.timeout:g}")
    missing = [p for p in args.paths if not Path(p).exists()]
    if missing:
        raise InvalidOptionError(f"no such notebook or folder: {missing[0]}")
    grades = grade(
        [Path(p) for p in args.paths],
        cell_timeout=args.timeout,
        fast=not args.full,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    if args.json:
        print(format_json(grades))
    elif args.csv:
        print(format_csv(grades), end="")
    else:
        print(format_table(grades))
    return 0


def register(sub: Subparsers) -> None:
    """Add ``exercises list|export|grade``."""
    ex = sub.add_parser("exercises", help="classroom exercises: list them, export student notebooks, grade")
    exsub = ex.add_subparsers(dest="exercises_command", required=True, parser_class=type(ex))
    ls = exsub.add_parser("list", help="every exercise, its notebook and what it computes")
    ls.set_defaults(func=_cmd_list)

    exp = exsub.add_parser("export", help="the notebooks with solutions cut (nbgrader's markers) and outputs cleared")
    exp.add_argument("--student", required=True, metavar="OUT_DIR", help="where to write the student notebooks")
    exp.add_argument("--notebooks", metavar="DIR", help="the reference notebooks (default: the checkout's notebooks/)")
    exp.add_argument("--force", action="store_true", help="overwrite notebooks already in OUT_DIR")
    exp.set_defaults(func=_cmd_export)

    gr = exsub.add_parser(
        "grade",
        help="execute filled-in notebooks and print a student x exercise pass/fail table",
        description="Each folder is one student (its *.ipynb are graded); a file's student is its folder.",
    )
    gr.add_argument("paths", nargs="+", metavar="NOTEBOOK_OR_DIR")
    gr.add_argument("--timeout", type=float, default=120.0, metavar="S", help="seconds per cell (default 120)")
    gr.add_argument("--full", action="store_true", help="run without RBSL_LAB_FAST=1")
    fmt = gr.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="one JSON object per grade")
    fmt.add_argument("--csv", action="store_true", help="CSV: student, notebook, exercise, status, reason")
    gr.set_defaults(func=_cmd_grade)
