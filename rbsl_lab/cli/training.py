"""``rbsl-lab train|eval|sweep|demo``: training runs, their evaluation, grids of them."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rbsl_lab.cli.common import (
    bounded_int,
    cycle_bar,
    episodes_int,
    parse_overrides,
    print_summary,
    progress,
    seed_int,
    seed_list,
    split_list,
)

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


#: ``train`` options that define a fresh run; ``--resume`` takes the run's config.json instead.
_FRESH_ONLY = ("algo", "task", "mix", "seed", "preset", "variant", "out")


def _cmd_train(args: argparse.Namespace) -> int:
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.runs import read_config
    from rbsl_lab.train import resume, train

    data_dir = Path(args.data_dir) if args.data_dir else None
    if args.resume:
        given = [f"--{k}" for k in _FRESH_ONLY if getattr(args, k) is not None]
        given += ["--set"] if args.set else []
        given += ["--tensorboard"] if args.tensorboard else []
        if given:
            raise InvalidOptionError(
                f"--resume continues a run as its config.json says; it takes no {', '.join(given)} (only --data-dir)"
            )
        run_dir = Path(args.resume)
        cfg = read_config(run_dir)
    else:
        missing = [f"--{k}" for k in ("algo", "task", "mix", "out") if getattr(args, k) is None]
        if missing:
            raise InvalidOptionError(f"train needs {', '.join(missing)} (or --resume DIR)")
        overrides = parse_overrides(args.set)
        if args.tensorboard:
            overrides["tensorboard"] = True
        seed = 0 if args.seed is None else args.seed
        preset = args.preset or "tiny"
        variant = args.variant or "paper"
        cfg = resolve_config(args.algo, args.task, args.mix, seed, preset, variant, **overrides)
        run_dir = Path(args.out)
    with cycle_bar(cfg.cycles, f"{cfg.algo} {cfg.task} {cfg.mix} seed {cfg.seed}") as on_cycle:
        if args.resume:
            summary = resume(run_dir, data_dir, on_cycle=on_cycle)
        else:
            summary = train(cfg, run_dir, data_dir, on_cycle=on_cycle)
    print_summary(summary)
    print(f"run directory: {run_dir}")
    return 0


def _cmd_eval(args: argparse.Namespace) -> int:
    import json

    from tqdm import tqdm

    from rbsl_lab.algos.config import check_cost_limit
    from rbsl_lab.evaluate import evaluate, format_metrics
    from rbsl_lab.train import load_agent, save_episodes

    run_dir = Path(args.run_dir)
    if args.limit is not None:
        check_cost_limit(args.limit)
    loaded = [(which, *load_agent(run_dir, which, args.limit)) for which in ("latest", "best")]  # both, before any work
    results: dict[str, Any] = {}
    for which, cfg, agent, cycle in loaded:
        results["limit"] = cfg.limit_record()
        with tqdm(total=args.episodes, desc=f"eval {which}", unit="ep", disable=None) as bar:
            ev = evaluate(
                agent, cfg.task, args.episodes, cfg.gamma, use_recovery=not args.no_recovery, on_episodes=bar.update
            )
        label = "final" if which == "latest" else "best"
        results[label] = {"checkpoint": which, "cycle": cycle, **ev.metrics}
        name = f"eval_{label}_{args.episodes}" + (f"_limit{args.limit:g}" if args.limit is not None else "")
        name += "_norecovery" if args.no_recovery else ""
        save_episodes(run_dir / "evals" / f"{name}.npz", ev)
    if args.json:
        print(json.dumps(results, indent=2))
        return 0
    limit = results["limit"]
    if limit is not None:
        switching = " (switching off: --no-recovery)" if args.no_recovery and cfg.algo == "rbsl" else ""
        print(
            f"limit: l = {limit['per_episode']:g} violations per episode = {limit['q_c']:.4f} on the scale of "
            f"its {limit['q_c_form']} Q_C, used by {limit['used_by']}{switching}"
        )
    for label in ("final", "best"):
        res = results[label]
        metrics = {k: float(v) for k, v in res.items() if k.startswith("eval/")}
        print(format_metrics(f"{label} ({res['checkpoint']} checkpoint, cycle {res['cycle']})", metrics))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.results import aggregate, collect, format_table
    from rbsl_lab.sweep import RunOutcome, check_existing, plan, run_sweep

    seeds = seed_list(args.seeds)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InvalidOptionError(f"--out {out}: is a file, not a folder for run directories")
    lists = {"--algos": split_list(args.algos), "--tasks": split_list(args.tasks), "--mixes": split_list(args.mixes)}
    empty = [k for k, v in lists.items() if not v]
    if empty:
        raise InvalidOptionError(f"{empty[0]} names nothing")
    items = plan(
        lists["--algos"], lists["--tasks"], lists["--mixes"], seeds, args.preset, args.variant, out,
        parse_overrides(args.set),
    )  # fmt: skip
    check_existing(items)
    if args.backend == "local" and out.exists() and not os.access(out, os.W_OK | os.X_OK):
        raise InvalidOptionError(f"--out {out}: not writable")
    done = sum((it.run_dir / "summary.json").exists() for it in items)
    data_dir = Path(args.data_dir) if args.data_dir else None
    if data_dir is None and any(it.cfg.preset == "small" for it in items):
        from rbsl_lab.cli.datasets import fill_cache

        fill_cache(sorted({it.cfg.task for it in items if it.cfg.preset == "small"}), None, args.workers)
    failed: list[str] = []
    notes: list[str] = []
    with tqdm(total=len(items), initial=done, desc="sweep", unit="run", disable=None) as bar:
        if args.backend == "ray":
            from rbsl_lab.sweep_ray import run_sweep_ray

            def report(failure: Any) -> None:
                failed.append(f"{failure.item.run_dir}: {failure.error}")
                tqdm.write(f"rbsl-lab: run failed: {failed[-1]}", file=sys.stderr)

            run_sweep_ray(
                items, data_dir, args.address, args.workers, args.ray_files,
                on_done=lambda it, s: bar.update(1), on_fail=report,
            )  # fmt: skip
            interrupted = False
        else:

            def settle(o: RunOutcome) -> None:
                if o.status == "done":
                    bar.update(1)
                    tqdm.write(f"done: {o.item.run_dir}")
                elif o.status == "failed":
                    failed.append(f"{o.item.run_dir}: {o.message}")
                    tqdm.write(f"rbsl-lab: run failed: {failed[-1]}", file=sys.stderr)
                elif o.status == "skipped" and o.message != "finished earlier":
                    notes.append(f"{o.item.run_dir}: {o.message}")
                    tqdm.write(f"skipped: {notes[-1]}")

            result = run_sweep(items, args.workers, data_dir, on_outcome=settle)
            interrupted = result.interrupted
            notes += [f"{o.item.run_dir}: cancelled while training (resumable)" for o in result.of("cancelled")]
    if interrupted:
        cancelled = [o.item.run_dir for o in result.of("cancelled")]
        queued = result.of("not started")
        print(
            f"rbsl-lab: sweep interrupted: {len(cancelled)} running run(s) stopped (resumable), "
            f"{len(queued)} queued run(s) not started; run the same sweep again to go on",
            file=sys.stderr,
        )
        for run_dir in cancelled:
            print(f"  stopped: {run_dir}", file=sys.stderr)
        return 130
    if any((it.run_dir / "summary.json").exists() for it in items):
        print(format_table(aggregate(collect(out))))
    if notes:
        print(f"{len(notes)} run(s) not finished by this sweep:")
        for line in notes:
            print(f"  {line}")
    if failed:
        print(
            f"rbsl-lab: {len(failed)} of {len(items)} runs failed (run the same sweep again to retry them):",
            file=sys.stderr,
        )
        for line in failed:
            print(f"  {line}", file=sys.stderr)
        return 1
    return 0


#: Under the demo's table: why its costs are far above the paper's Table I.
DEMO_COST_NOTE = (
    "Why these costs are far above the paper's: the tiny preset trains 3,000 goal-side updates on 500+500\n"
    "episodes, and the paper's box (the default) counts far more steps than the release's box, which the\n"
    "paper's Table I was measured on (the shipped Push expert: 6.48 violations per episode on the paper's box,\n"
    '0.11 on the release\'s). README, "Results": both boxes, cell by cell.'
)


def _cmd_demo(args: argparse.Namespace) -> int:
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.results import aggregate, collect, format_table
    from rbsl_lab.tour import format_rows, tour_task
    from rbsl_lab.train import resume, train

    print("1. The four tasks: the scripted cost-blind expert and the random policy")
    rows = []
    with progress(4 * 2 * args.tour_episodes, "tour", "episodes") as update:  # plain lines into a log
        for name in ("reach", "push", "pickandplace", "slide"):
            for policy in ("expert", "random"):
                rows.append(tour_task(name, policy, args.tour_episodes, 0, on_episode=update))
    print(format_rows(rows))
    print(f"\n2. WGCSL and RbSL on {args.task} {args.mix} (tiny preset, seed {args.seed}), shipped data")
    root = Path(args.out)
    for algo in ("wgcsl", "rbsl"):
        cfg = resolve_config(algo, args.task, args.mix, args.seed, "tiny")
        run_dir = root / f"{algo}_{cfg.task}_{cfg.mix}_s{cfg.seed}"
        if (run_dir / "summary.json").exists():
            print(f"{run_dir}: finished earlier, reusing it")
            continue
        with cycle_bar(cfg.cycles, f"training {algo}", plain_every=10.0) as on_cycle:
            if (run_dir / "config.json").exists():
                resume(run_dir, on_cycle=on_cycle)
            else:
                train(cfg, run_dir, on_cycle=on_cycle)
    print()
    print(format_table(aggregate(collect(root))))
    print(DEMO_COST_NOTE)
    print(f"\nrun directories under {root}/ (rbsl-lab eval DIR, rbsl-lab table {root})")
    return 0


def register(sub: Subparsers) -> None:
    """Add ``train``, ``eval``, ``sweep`` and ``demo``."""
    tr = sub.add_parser("train", help="train gcsl, wgcsl, gofar, amlag or rbsl on a dataset mixture")
    tr.add_argument("--algo", help="gcsl, wgcsl, gofar, amlag or rbsl")
    tr.add_argument("--task", help="reach, push, pickandplace or slide")
    tr.add_argument("--mix", help="expert-random mixture, e.g. 0.5-0.5")
    tr.add_argument("--seed", type=seed_int, default=None, help="run seed (default 0)")
    tr.add_argument("--preset", default=None, help="smoke, tiny (default), small (the cached larger data) or paper")
    tr.add_argument("--variant", default=None, help="paper (default) or release")
    tr.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override a config field")
    tr.add_argument("--out", help="new run directory")
    tr.add_argument("--data-dir", default=None, help="dataset folder (default: the shipped datasets/)")
    tr.add_argument(
        "--resume",
        default=None,
        metavar="DIR",
        help="continue a killed run as its config.json says (with --data-dir only)",
    )
    tr.add_argument(
        "--tensorboard",
        action="store_true",
        help="also write TensorBoard event files beside metrics.jsonl (needs rbsl_lab[tensorboard])",
    )
    tr.set_defaults(func=_cmd_train)

    ev = sub.add_parser("eval", help="evaluate a run's final and best checkpoints")
    ev.add_argument("run_dir", help="run directory")
    ev.add_argument("--episodes", type=episodes_int, default=100, help="episodes (default 100)")
    ev.add_argument(
        "--limit",
        type=float,
        default=None,
        help="RbSL: switching limit l in violations per episode (converted to Q_C's scale)",
    )
    ev.add_argument("--no-recovery", action="store_true", help="RbSL: act with pi_g only (ablation)")
    ev.add_argument("--json", action="store_true", help="print JSON")
    ev.set_defaults(func=_cmd_eval)

    sw = sub.add_parser("sweep", help="a grid of runs on a process pool or Ray (finished runs skipped, others resumed)")
    sw.add_argument("--algos", default="gcsl,wgcsl,gofar,amlag,rbsl", help="comma-separated algorithms")
    sw.add_argument("--tasks", default="push", help="comma-separated tasks")
    sw.add_argument(
        "--mixes", default="0.5-0.5", help="comma-separated mixtures, or 'paper': each task's Table I mixtures"
    )
    sw.add_argument("--seeds", default="0,1,2", help="comma-separated seeds")
    sw.add_argument("--preset", default="tiny", help="smoke, tiny, small or paper")
    sw.add_argument("--variant", default="paper", help="paper or release")
    sw.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override a config field")
    sw.add_argument("--workers", type=bounded_int(1, 256), default=2, help="parallel runs (default 2)")
    sw.add_argument("--data-dir", default=None, help="dataset folder (default: the shipped datasets/)")
    sw.add_argument("--out", required=True, help="folder for the run directories")
    sw.add_argument(
        "--backend", default="local", choices=["local", "ray"], help="local process pool (default) or Ray tasks"
    )
    sw.add_argument(
        "--address", default=None, help="Ray: a cluster's address (default: start a local Ray instance on 127.0.0.1)"
    )
    sw.add_argument(
        "--ray-files",
        default="shared",
        choices=["shared", "copy"],
        help="Ray: run directories on a file system every node shares (default), or copied back per run",
    )
    sw.set_defaults(func=_cmd_sweep)

    demo = sub.add_parser("demo", help="the README's main job: a tour, then WGCSL vs RbSL on shipped data")
    demo.add_argument("--task", default="reach", help="task for the training part (default reach)")
    demo.add_argument("--mix", default="0.1-0.9", help="mixture (default 0.1-0.9, a cell of the paper's Table I)")
    demo.add_argument("--seed", type=seed_int, default=0, help="seed (default 0)")
    demo.add_argument(
        "--tour-episodes", type=bounded_int(1, 1000), default=10, help="tour episodes per task and policy"
    )
    demo.add_argument("--out", default="runs/demo", help="where the two runs go (default runs/demo)")
    demo.set_defaults(func=_cmd_demo)
