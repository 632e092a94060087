"""The ``rbsl-lab`` command line: one entry point, one subcommand per job.

Bad input (an unknown task, a bad flag, a malformed file) prints one line,
``rbsl-lab: error: ...``, and exits with code 2; nothing on disk is touched.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from rbsl_lab.errors import RbslError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (no usage dump) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def _task_list(text: str) -> list[str]:
    from rbsl_lab.envs import TASKS, get_task

    if text == "all":
        return list(TASKS)
    return [get_task(t).name for t in text.split(",") if t.strip()]


def _cmd_tour(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.tour import format_rows, tour_task

    tasks = _task_list(args.tasks)
    policies = args.policies.split(",")
    from rbsl_lab.data.experts import make_policy

    for p in policies:  # validate every name before any work starts
        make_policy(p, tasks[0])
    rows = []
    with tqdm(total=len(tasks) * len(policies) * args.episodes, desc="tour", unit="ep", disable=None) as bar:
        for name in tasks:
            for policy in policies:
                frame = Path(args.frames) / f"{name}.png" if args.frames and policy == policies[0] else None
                rows.append(tour_task(name, policy, args.episodes, args.seed, on_episode=bar.update, frame_path=frame))
    print(format_rows(rows))
    if args.frames:
        print(f"start frames written to {args.frames}/")
    return 0


def _cmd_envs(args: argparse.Namespace) -> int:
    from rbsl_lab.envs import TASKS, CostBox

    print(f"{'name':<14}{'gymnasium id':<40}{'obs':>5}  {'obstacle half-extents':<24}{'paper cost box':<24}")
    for spec in TASKS.values():
        half = " ".join(f"{h:.3f}" for h in spec.obstacle_half)
        box = CostBox.paper(spec)
        cost = " ".join(f"{h:.3f}" if a else "  -  " for h, a in zip(box.half_width, box.axes, strict=True))
        print(f"{spec.name:<14}{spec.env_id:<40}{spec.obs_dim:>5}  {half:<24}{cost:<24}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The full ``rbsl-lab`` parser (exposed for tests and documentation)."""
    parser = _Parser(prog="rbsl-lab", description="Safe offline goal-conditioned RL (RbSL) made visible.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    tour = sub.add_parser("tour", help="roll out scripted policies on the four tasks; print success and cost")
    tour.add_argument("--tasks", default="all", help="comma-separated task names, or 'all' (default)")
    tour.add_argument("--policies", default="expert,random", help="comma-separated: expert, random")
    tour.add_argument("--episodes", type=_positive_int, default=20, help="episodes per task and policy")
    tour.add_argument("--seed", type=int, default=0, help="base seed (episode i uses seed + i)")
    tour.add_argument("--frames", default=None, help="directory to save each task's start frame (PNG)")
    tour.set_defaults(func=_cmd_tour)

    envs = sub.add_parser("envs", help="list the four obstacle tasks and their geometry")
    envs.set_defaults(func=_cmd_envs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (also used by ``sys.exit``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except RbslError as exc:
        print(f"rbsl-lab: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("rbsl-lab: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
