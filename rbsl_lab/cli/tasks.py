"""``rbsl-lab tour`` and ``rbsl-lab envs``: the four obstacle tasks."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rbsl_lab.cli.common import bounded_int, episodes_int, split_list, task_list

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def _cmd_tour(args: argparse.Namespace) -> int:
    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.viz import check_gl_backend

    check_gl_backend()  # before anything imports mujoco
    tasks = task_list(args.tasks)
    if not tasks:
        raise InvalidOptionError(f"--tasks names no task (got {args.tasks!r}); e.g. reach,push or all")
    policies = split_list(args.policies)
    if not policies:
        raise InvalidOptionError("--policies names no policy")
    from tqdm import tqdm

    from rbsl_lab.data.experts import make_policy
    from rbsl_lab.paths import check_folder_target
    from rbsl_lab.tour import format_rows, tour_task

    if args.frames:
        check_folder_target(Path(args.frames), "--frames")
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
    from rbsl_lab.envs import ALL_TASKS, CostBox

    print(f"{'name':<14}{'gymnasium id':<40}{'obs':>5}  {'obstacle half-extents':<24}{'paper cost box':<24}")
    for spec in ALL_TASKS.values():
        half = " ".join(f"{h:.3f}" for h in spec.obstacle_half)
        box = CostBox.paper(spec)
        cost = " ".join(f"{h:.3f}" if a else "  -  " for h, a in zip(box.half_width, box.axes, strict=True))
        print(f"{spec.name:<14}{spec.env_id:<40}{spec.obs_dim:>5}  {half:<24}{cost:<24}")
    return 0


def register(sub: Subparsers) -> None:
    """Add ``tour`` and ``envs``."""
    tour = sub.add_parser("tour", help="roll out scripted policies on the four tasks; print success and cost")
    tour.add_argument("--tasks", default="all", help="comma-separated task names, or 'all' (default)")
    tour.add_argument("--policies", default="expert,random", help="comma-separated: expert, random")
    tour.add_argument("--episodes", type=episodes_int, default=20, help="episodes per task and policy")
    tour.add_argument("--seed", type=bounded_int(0, 2**31 - 1), default=0, help="base seed (episode i uses seed + i)")
    tour.add_argument("--frames", default=None, help="directory to save each task's start frame (PNG)")
    tour.set_defaults(func=_cmd_tour)

    envs = sub.add_parser("envs", help="list the obstacle tasks (four Fetch, one Panda) and their geometry")
    envs.set_defaults(func=_cmd_envs)
