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

    nb_width = max(len("notebook"), *(len(ex.notebook) for ex in EXERCISES.values()))
    name_width = max(len("exercise"), *(len(ex.name) for ex in EXERCISES.values()))
    print(f"{'notebook':{nb_width}s}  {'exercise':{name_width}s}  what it computes")
    for ex in EXERCISES.values():
        print(f"{ex.notebook:{nb_width}s}  {ex.name:{name_width}s}  {ex.summary}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from rbsl_lab.exercises.notebooks import export_student, notebooks_dir

    source = Path(args.notebooks) if args.notebooks else notebooks_dir()
    written = export_student(source, Path(args.student), force=args.force)
    print(f"wrote {len(written)} student notebooks (solutions cut, outputs cleared) to {args.student}")
    return 0


def _cmd_grade(args: argparse.Namespace) -> int:
    import math

    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.exercises.grading import grade
    from rbsl_lab.exercises.reports import format_gradebook, format_json, format_table, write_feedback
    from rbsl_lab.paths import check_folder_target

    if not math.isfinite(args.timeout) or args.timeout <= 0:
        raise InvalidOptionError(f"--timeout must be a positive number of seconds, got {args.timeout:g}")
    if args.workers < 1:
        raise InvalidOptionError(f"--workers must be at least 1, got {args.workers}")
    missing = [p for p in args.paths if not Path(p).exists()]
    if missing:
        raise InvalidOptionError(f"no such notebook or folder: {missing[0]}")
    if args.feedback:
        check_folder_target(Path(args.feedback), "--feedback")
        Path(args.feedback).mkdir(parents=True, exist_ok=True)  # refused now, before any grading
    report = grade(
        [Path(p) for p in args.paths],
        cell_timeout=args.timeout,
        fast=not args.full,
        run_all=args.run_all,
        workers=args.workers,
        sandbox=not args.no_sandbox,
        seed=args.seed,
        progress=lambda line: print(line, file=sys.stderr, flush=True),
    )
    if args.json:
        print(format_json(report))
    elif args.csv:
        print(format_gradebook(report), end="")
    else:
        print(format_table(report))
    if args.feedback:
        written = write_feedback(report, Path(args.feedback))
        print(f"wrote {len(written)} feedback files to {args.feedback}", file=sys.stderr)
    if not report.sandboxed:
        print("rbsl-lab: warning: graded WITHOUT a sandbox (--no-sandbox)", file=sys.stderr)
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
        help="grade filled-in notebooks, each student contained in a sandbox; a student x exercise table",
        description=(
            "Each folder is one student (its *.ipynb are graded); a file's student is its folder. Each student's "
            "notebooks run in a throwaway copy inside a bubblewrap sandbox (no network, no writes outside the copy, "
            "resource limits); their functions' outputs come back as data and are compared here, with random cases "
            "from a seed drawn fresh for each run. By default only the exercise cells and the cells tagged 'imports' "
            "run (plus every cell's imports and definitions); --run-all runs whole notebooks."
        ),
    )
    gr.add_argument("paths", nargs="+", metavar="NOTEBOOK_OR_DIR")
    gr.add_argument(
        "--timeout",
        type=float,
        default=120.0,
        metavar="S",
        help="seconds each cell, and each call of an exercise's function, may run (default 120)",
    )
    gr.add_argument("--full", action="store_true", help="run without RBSL_LAB_FAST=1")
    gr.add_argument("--run-all", action="store_true", help="run every cell (catches notebooks that break)")
    gr.add_argument("--workers", type=int, default=2, metavar="N", help="students graded at once (default 2)")
    gr.add_argument(
        "--no-sandbox", action="store_true", help="run student code WITHOUT containment (stated in every output)"
    )
    gr.add_argument("--seed", type=int, metavar="N", help="seed of the random cases (default: a fresh one, reported)")
    gr.add_argument("--feedback", metavar="DIR", help="write one Markdown feedback file per student into DIR")
    fmt = gr.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="the run and one JSON object per grade")
    fmt.add_argument(
        "--csv", action="store_true", help="a gradebook: one row per student, a column of points per exercise, total"
    )
    gr.set_defaults(func=_cmd_grade)
