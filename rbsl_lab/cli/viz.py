"""``rbsl-lab render|plot``: pictures of stored episodes and figures of finished runs."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def episode_list(text: str) -> list[int]:
    """An argparse type: comma-separated episode indices ``"0,3"`` (each >= 0)."""
    from rbsl_lab.cli.common import split_list

    items = split_list(text)
    try:
        values = [int(x) for x in items]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected episode numbers like 0,3, got {text!r}") from None
    if not values or any(v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected episode numbers >= 0 like 0,3, got {text!r}")
    return values


def _cmd_render(args: argparse.Namespace) -> int:
    from rbsl_lab.viz import check_gl_backend

    check_gl_backend()  # before anything imports mujoco
    from tqdm import tqdm

    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.viz.episodes import dataset_episodes, run_episodes
    from rbsl_lab.viz.export import check_output, frame_count, render_file

    if (args.run_dir is None) == (args.dataset is None):
        raise InvalidOptionError("render needs a RUN_DIR or --dataset PATH (one of them)")
    out = Path(args.out)
    suffix = check_output(out, args.force)  # before any work
    if args.dataset is not None:
        episodes = dataset_episodes(Path(args.dataset), args.episodes)
    else:
        episodes = run_episodes(Path(args.run_dir), args.which, args.episodes)
    with tqdm(total=frame_count(episodes, suffix), desc="MuJoCo frames", unit="frame", disable=None) as bar:
        render_file(episodes, out, force=args.force, on_frame=lambda: bar.update(1))
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {len(episodes)} episode(s))")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from rbsl_lab.viz.figures import plot_runs, png_available

    written = plot_runs(
        Path(args.root),
        Path(args.out),
        args.which,
        png=not args.no_png,
        standalone=args.standalone,
        cost_box=args.cost_box,
    )
    for path in written:
        print(f"wrote {path}")
    if not args.no_png and not png_available():
        print("PNGs skipped: kaleido or a Chromium for it is missing (HTML written)")
    return 0


def register(sub: Subparsers) -> None:
    """Add ``render`` and ``plot``."""
    rd = sub.add_parser(
        "render",
        help="stored episodes of a run (or a dataset) as standalone 3-D HTML, a GIF or a PNG strip",
        description="Writes FILE.html (3-D, animated, offline), FILE.gif or FILE.png (MuJoCo frames).",
    )
    rd.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="a run directory (its stored evaluation episodes)")
    rd.add_argument("--dataset", metavar="PATH", help="a dataset .npz instead (episodes replayed from their seeds)")
    rd.add_argument(
        "--which", choices=["final", "best"], default="final", help="the run's final (default) or best evaluation"
    )
    rd.add_argument("--episodes", type=episode_list, default=[0], metavar="I,J", help="episode indices (default 0)")
    rd.add_argument("--out", required=True, metavar="FILE", help="FILE.html, FILE.gif or FILE.png")
    rd.add_argument("--force", action="store_true", help="overwrite an existing output")
    rd.set_defaults(func=_cmd_render)

    pl = sub.add_parser("plot", help="learning curves of every cell and the success/cost trade-off, as HTML (and PNG)")
    pl.add_argument("root", metavar="RUNS_ROOT", help="folder holding finished run directories")
    pl.add_argument("--out", required=True, metavar="DIR", help="output folder")
    pl.add_argument("--which", choices=["final", "best"], default="final", help="evaluation of the trade-off plot")
    pl.add_argument("--no-png", action="store_true", help="HTML only")
    pl.add_argument(
        "--standalone",
        action="store_true",
        help="inline plotly.js in every HTML file (~4.7 MB each) so each works copied alone "
        "(default: one shared plotly.min.js beside them)",
    )
    from rbsl_lab.cli.results import add_cost_box

    add_cost_box(pl)
    pl.set_defaults(func=_cmd_plot)
