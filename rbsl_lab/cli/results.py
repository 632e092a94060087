"""``rbsl-lab table|curve|tradeoff|ablation``: results over finished runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from rbsl_lab.cli.common import positive_int, seed_list, split_list

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def _cmd_table(args: argparse.Namespace) -> int:
    from rbsl_lab.results import collect
    from rbsl_lab.runs import RunDirError
    from rbsl_lab.table_formats import render_table

    root = Path(args.root)
    if not root.is_dir():
        raise RunDirError(f"{root}: " + ("not a directory" if root.exists() else "no such directory"))
    rows = collect(root)  # one line naming a damaged summary.json
    if not rows:
        raise RunDirError(f"{root}: holds no finished run (no summary.json below it)")
    if args.where:
        from rbsl_lab.results import filter_rows

        rows = filter_rows(rows, args.where)  # one line naming a bad condition
        if not rows:
            raise RunDirError(f"{root}: no finished run matches --where {' '.join(args.where)}")
    sys.stdout.write(render_table(rows, args.format, args.which, args.cost_box))
    return 0


def _cmd_curve(args: argparse.Namespace) -> int:
    from rbsl_lab.results import format_curve, learning_curve
    from rbsl_lab.runs import RunDirError

    curves = [(Path(d), learning_curve(Path(d))) for d in args.run_dirs]  # every run read before printing
    for run_dir, points in curves:
        if (run_dir / "summary.json").exists() and not any(p["kind"] == "final" for p in points):
            raise RunDirError(
                f"{run_dir / 'metrics.jsonl'}: the run finished but its final evaluation line is missing or cut "
                "(a damaged log; summary.json still holds the final evaluation)"
            )
    print("\n\n".join(format_curve(run_dir, points) for run_dir, points in curves))
    return 0


def _cmd_tradeoff(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.tradeoff import check_inputs, evaluate_limits, to_csv, to_markdown, tradeoff_points

    study = Path(args.study)
    limits, rbsl = check_inputs(study, args.limits, Path(args.out) if args.out else None)  # before any work
    with tqdm(total=len(rbsl) * (len(limits) + 1) * args.episodes, desc="tradeoff", unit="ep", disable=None) as bar:
        for run in rbsl:
            evaluate_limits(run, limits, args.episodes, force=args.force, on_episodes=bar.update)
    points = tradeoff_points(study, args.cost_box)
    text = to_markdown(points, args.cost_box)
    print(text)
    if args.out:
        from rbsl_lab.paths import atomic_write_bytes

        out = Path(args.out)
        atomic_write_bytes(out / "tradeoff.md", text.encode())
        atomic_write_bytes(out / "tradeoff.csv", to_csv(points).encode())
        written = [out / "tradeoff.md", out / "tradeoff.csv"]
        if not args.no_plot:
            from rbsl_lab.viz.figures.curves import tradeoff_curves
            from rbsl_lab.viz.figures.output import write_figure

            # plotly.js once per folder, shared with rbsl-lab plot's figures
            fig = tradeoff_curves(points, args.cost_box)
            written += write_figure(fig, out / "tradeoff_limits.html", plotlyjs="directory", png=not args.no_png)
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _cmd_ablation(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.ablation import ablation_rows, plan_ablation, to_markdown
    from rbsl_lab.cli.common import parse_overrides
    from rbsl_lab.paths import atomic_write_bytes
    from rbsl_lab.sweep import check_existing, run_sweep
    from rbsl_lab.tradeoff import evaluate_limits

    seeds = seed_list(args.seeds)
    study = Path(args.study)
    names = split_list(args.only) if args.only else None
    items = plan_ablation(study, args.task, args.mix, seeds, args.preset, parse_overrides(args.set), names)
    check_existing(items)
    done = sum((it.run_dir / "summary.json").exists() for it in items)
    data_dir = Path(args.data_dir) if args.data_dir else None
    if data_dir is None and args.preset == "small":
        from rbsl_lab.cli.datasets import fill_cache

        fill_cache([items[0].cfg.task], None, args.workers)
    with tqdm(total=len(items), initial=done, desc="ablation", unit="run", disable=None) as bar:
        report = run_sweep(items, args.workers, data_dir, on_outcome=lambda o: bar.update(o.status == "done"))
    if report.interrupted:
        print(
            "rbsl-lab: ablation interrupted; running runs stopped (resumable): run it again to go on", file=sys.stderr
        )
        return 130
    if report.failures:
        for failure in report.failures:
            print(f"rbsl-lab: run failed: {failure.item.run_dir}: {failure.error}", file=sys.stderr)
        return 1
    for it in tqdm(items, desc="pi_g alone", unit="run", disable=None):
        evaluate_limits(it.run_dir, (), args.episodes)
    text = to_markdown(ablation_rows(study))
    atomic_write_bytes(study / "ablation.md", text.encode())
    print(text, end="")
    return 0


def add_cost_box(parser: argparse.ArgumentParser) -> None:
    """``--cost-box paper|release``: which box a table's or figure's costs are on."""
    parser.add_argument(
        "--cost-box",
        choices=["paper", "release"],
        default="paper",
        help="costs on the paper's box (default; section V-A) or the release's (the box of the paper's Table I)",
    )


def register(sub: Subparsers) -> None:
    """Add ``table``, ``curve``, ``tradeoff`` and ``ablation``."""
    tb = sub.add_parser("table", help="Table I layout of the finished runs below a folder, beside the paper's")
    tb.add_argument("root", help="folder holding run directories")
    tb.add_argument("--which", choices=["final", "best"], default="final", help="final (default) or best evaluation")
    tb.add_argument(
        "--format",
        choices=["text", "markdown", "csv", "latex"],
        default="text",
        help="text (default: every column), markdown, csv (plain numbers) or latex (the paper's wide layout)",
    )
    add_cost_box(tb)
    tb.add_argument(
        "--where",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="only runs whose config has this value (any config field, e.g. preset=small; repeatable)",
    )
    tb.set_defaults(func=_cmd_table)

    cv = sub.add_parser("curve", help="a run's learning curve: every periodic evaluation, then the final one")
    cv.add_argument("run_dirs", nargs="+", metavar="DIR", help="run directories")
    cv.set_defaults(func=_cmd_curve)

    to = sub.add_parser(
        "tradeoff",
        help="RbSL's final checkpoints re-evaluated at several limits, against the other algorithms' finals",
    )
    to.add_argument("study", help="folder holding finished run directories")
    to.add_argument("--limits", default="0.5,1,1.5,3", help="limits l in violations per episode (default 0.5,1,1.5,3)")
    to.add_argument("--episodes", type=positive_int, default=100, help="evaluation episodes per setting (default 100)")
    to.add_argument("--force", action="store_true", help="evaluate again where results exist")
    to.add_argument("--out", default=None, metavar="DIR", help="also write tradeoff.md, .csv and the plotly figure")
    to.add_argument("--no-plot", action="store_true", help="no figure (tables only)")
    to.add_argument("--no-png", action="store_true", help="HTML figure only")
    add_cost_box(to)
    to.set_defaults(func=_cmd_tradeoff)

    ab = sub.add_parser("ablation", help="RbSL with each of its parts switched off alone (trains what is missing)")
    ab.add_argument("study", help="folder for the runs (one subfolder per entry)")
    ab.add_argument("--task", required=True, help="reach, push, pickandplace or slide")
    ab.add_argument("--mix", required=True, help="expert-random mixture, e.g. 0-1")
    ab.add_argument("--seeds", default="0,1,2", help="comma-separated seeds (default 0,1,2)")
    ab.add_argument("--preset", default="tiny", help="smoke, tiny (default), small or paper")
    ab.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override for every entry")
    ab.add_argument("--only", default=None, help="comma-separated entries (default: all)")
    ab.add_argument("--workers", type=positive_int, default=2, help="parallel runs (default 2)")
    ab.add_argument("--episodes", type=positive_int, default=100, help="pi_g-alone episodes per run (default 100)")
    ab.add_argument("--data-dir", default=None, help="dataset folder (default: the preset's)")
    ab.set_defaults(func=_cmd_ablation)
