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


def _clearance(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH in metres (e.g. 0.01,0.06), got {text!r}") from None
    return lo, hi


def _cmd_datasets_make(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.data import save
    from rbsl_lab.data.collect import CollectConfig, collect, make_command
    from rbsl_lab.data.dataset import DatasetError, card_path
    from rbsl_lab.envs import get_task

    out = Path(args.out)
    if out.suffix != ".npz":
        raise DatasetError(f"{out}: a dataset file must end in .npz")
    if not args.force:
        for p in (out, card_path(out)):
            if p.exists():
                raise DatasetError(f"{p}: already exists (use --force to overwrite)")
    cfg = CollectConfig(
        task=get_task(args.task).name,
        policy=args.policy,
        episodes=args.episodes,
        seed=args.seed,
        noise=args.noise,
        clearance=args.clearance,
        cost_box=args.cost_box,
    )
    cfg.check()
    with tqdm(total=cfg.episodes, desc=f"{cfg.task} {cfg.policy}", unit="ep", disable=None) as bar:
        ds = collect(cfg, workers=args.workers, on_progress=bar.update, command=make_command(cfg, str(out)))
    card = save(ds, out, force=args.force)
    print(
        f"wrote {out} ({card['episodes']} episodes): success {card['success_rate']:.3f}, "
        f"cost return {card['mean_cost_return']:.2f}, episodes with a violation {card['violation_share']:.2f}"
    )
    return 0


def _cmd_datasets_mix(args: argparse.Namespace) -> int:
    from rbsl_lab.data import load, mix, save
    from rbsl_lab.data.dataset import DatasetError, card_path

    out = Path(args.out)
    if not args.force:
        for p in (out, card_path(out)):
            if p.exists():
                raise DatasetError(f"{p}: already exists (use --force to overwrite)")
    ds = mix(load(args.expert), load(args.random), args.mixture, total=args.episodes)
    card = save(ds, out, force=args.force)
    print(f"wrote {out}: {card['expert_episodes']} expert + {card['random_episodes']} random episodes")
    return 0


def _cmd_datasets_list(args: argparse.Namespace) -> int:
    from rbsl_lab.data.catalog import format_listing, list_datasets

    print(format_listing(list_datasets(Path(args.dir) if args.dir else None)))
    return 0


def _cmd_datasets_info(args: argparse.Namespace) -> int:
    from rbsl_lab.data import load
    from rbsl_lab.data.catalog import format_info

    print(format_info(load(args.path), Path(args.path)))
    return 0


def _parse_overrides(items: list[str]) -> dict[str, object]:
    from dataclasses import fields

    from rbsl_lab.algos.config import TrainConfig
    from rbsl_lab.errors import InvalidOptionError

    types = {f.name: f.type for f in fields(TrainConfig)}
    out: dict[str, object] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or key not in types:
            valid = ", ".join(sorted(types))
            raise InvalidOptionError(f"--set {item!r}: expected FIELD=VALUE with a config field ({valid})")
        kind = str(types[key])
        try:
            if kind == "bool":
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                out[key] = text.lower() in ("true", "1")
            elif kind == "int":
                out[key] = int(text)
            elif kind == "float":
                out[key] = float(text)
            else:
                out[key] = text
        except ValueError:
            raise InvalidOptionError(f"--set {item!r}: {key} expects a {kind}") from None
    return out


def _cmd_train(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.runs import read_config
    from rbsl_lab.train import resume, train

    data_dir = Path(args.data_dir) if args.data_dir else None
    if args.resume:
        run_dir = Path(args.resume)
        cfg = read_config(run_dir)
    else:
        missing = [f"--{k}" for k in ("algo", "task", "mix", "out") if getattr(args, k) is None]
        if missing:
            from rbsl_lab.errors import InvalidOptionError

            raise InvalidOptionError(f"train needs {', '.join(missing)} (or --resume DIR)")
        cfg = resolve_config(
            args.algo, args.task, args.mix, args.seed, args.preset, args.variant, **_parse_overrides(args.set)
        )
        run_dir = Path(args.out)
    desc = f"{cfg.algo} {cfg.task} {cfg.mix} seed {cfg.seed}"
    with tqdm(total=cfg.cycles, desc=desc, unit="cycle", disable=None) as bar:

        def on_cycle(cycle: int, metrics: dict[str, float]) -> None:
            bar.n = cycle
            bar.refresh()

        if args.resume:
            summary = resume(run_dir, data_dir, on_cycle=on_cycle)
        else:
            summary = train(cfg, run_dir, data_dir, on_cycle=on_cycle)
    _print_summary(summary)
    print(f"run directory: {run_dir}")
    return 0


def _print_summary(summary: dict[str, object]) -> None:
    from rbsl_lab.evaluate import format_metrics

    final = summary["final"]
    best = summary["best"]
    assert isinstance(final, dict) and isinstance(best, dict)
    print(format_metrics("final", final))
    print(format_metrics(f"best (cycle {best['cycle']}, optimistic)", best["metrics"]))


def _cmd_eval(args: argparse.Namespace) -> int:
    import json

    from tqdm import tqdm

    from rbsl_lab.evaluate import evaluate, format_metrics
    from rbsl_lab.runs import RunDirError
    from rbsl_lab.train import load_agent, save_episodes

    run_dir = Path(args.run_dir)
    if args.limit is not None and args.limit < 0:
        raise RunDirError(f"--limit must be >= 0, got {args.limit}")
    results = {}
    for which in ("latest", "best"):
        cfg, agent, cycle = load_agent(run_dir, which, args.limit)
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
    else:
        for label, res in results.items():
            metrics = {k: float(v) for k, v in res.items() if k.startswith("eval/")}
            print(format_metrics(f"{label} ({res['checkpoint']} checkpoint, cycle {res['cycle']})", metrics))
    return 0


def _cmd_table(args: argparse.Namespace) -> int:
    from rbsl_lab.results import aggregate, collect, format_table
    from rbsl_lab.runs import RunDirError

    root = Path(args.root)
    if not root.is_dir():
        raise RunDirError(f"{root}: no such directory")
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


def _cmd_demo(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.results import aggregate, collect, format_table
    from rbsl_lab.tour import format_rows, tour_task
    from rbsl_lab.train import resume, train

    print("1. The four tasks: the scripted cost-blind expert and the random policy")
    rows = []
    with tqdm(total=4 * 2 * args.tour_episodes, desc="tour", unit="ep", disable=None) as bar:
        for name in ("reach", "push", "pickandplace", "slide"):
            for policy in ("expert", "random"):
                rows.append(tour_task(name, policy, args.tour_episodes, 0, on_episode=bar.update))
    print(format_rows(rows))
    print(f"\n2. WGCSL and RbSL on {args.task} {args.mix} (tiny preset, seed {args.seed}), shipped data")
    root = Path(args.out)
    for algo in ("wgcsl", "rbsl"):
        cfg = resolve_config(algo, args.task, args.mix, args.seed, "tiny")
        run_dir = root / f"{algo}_{cfg.task}_{cfg.mix}_s{cfg.seed}"
        if (run_dir / "summary.json").exists():
            print(f"{run_dir}: finished earlier, reusing it")
            continue
        with tqdm(total=cfg.cycles, desc=algo, unit="cycle", disable=None) as bar:

            def on_cycle(cycle: int, metrics: dict[str, float]) -> None:
                bar.n = cycle
                bar.refresh()

            if (run_dir / "config.json").exists():
                resume(run_dir, on_cycle=on_cycle)
            else:
                train(cfg, run_dir, on_cycle=on_cycle)
    print()
    print(format_table(aggregate(collect(root))))
    print(f"\nrun directories under {root}/ (rbsl-lab eval DIR, rbsl-lab table {root})")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.results import aggregate, collect, format_table
    from rbsl_lab.sweep import plan, run_sweep

    def split(text: str) -> list[str]:
        return [x.strip() for x in text.split(",") if x.strip()]

    try:
        seeds = [int(s) for s in split(args.seeds)]
    except ValueError:
        from rbsl_lab.errors import InvalidOptionError

        raise InvalidOptionError(f"--seeds expects comma-separated whole numbers, got {args.seeds!r}") from None
    out = Path(args.out)
    items = plan(
        split(args.algos), split(args.tasks), split(args.mixes), seeds, args.preset, args.variant, out,
        _parse_overrides(args.set),
    )  # fmt: skip
    done = sum((it.run_dir / "summary.json").exists() for it in items)
    data_dir = Path(args.data_dir) if args.data_dir else None
    with tqdm(total=len(items), initial=done, desc="sweep", unit="run", disable=None) as bar:
        run_sweep(items, args.workers, data_dir, on_done=lambda it, s: bar.update(1))
    print(format_table(aggregate(collect(out))))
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

    datasets = sub.add_parser("datasets", help="make, mix, list and inspect offline datasets")
    dsub = datasets.add_subparsers(dest="datasets_command", required=True, parser_class=_Parser)
    make = dsub.add_parser("make", help="collect a dataset with the scripted expert or the random policy")
    make.add_argument("--task", required=True, help="reach, push, pickandplace or slide")
    make.add_argument("--policy", required=True, choices=["expert", "random"])
    make.add_argument("--episodes", type=_positive_int, required=True, help="number of 50-step episodes")
    make.add_argument("--seed", type=int, default=0, help="collection seed (default 0)")
    make.add_argument("--workers", type=_positive_int, default=1, help="processes (output does not depend on it)")
    make.add_argument("--noise", type=float, default=0.1, help="expert's Gaussian action noise (default 0.1)")
    make.add_argument("--clearance", type=_clearance, default=(0.01, 0.06), help="expert's detour clearance range")
    make.add_argument("--cost-box", default="paper", choices=["paper", "release"], help="cost region (default paper)")
    make.add_argument("--out", required=True, help="output .npz (its card .json is written beside it)")
    make.add_argument("--force", action="store_true", help="overwrite an existing dataset")
    make.set_defaults(func=_cmd_datasets_make)
    mixp = dsub.add_parser("mix", help="an expert-random mixture of two datasets (e.g. 0.5-0.5)")
    mixp.add_argument("--expert", required=True, help="expert dataset .npz")
    mixp.add_argument("--random", required=True, help="random dataset .npz")
    mixp.add_argument("--mixture", required=True, help="EXPERT-RANDOM shares summing to 1, e.g. 0.2-0.8")
    mixp.add_argument("--episodes", type=_positive_int, default=None, help="episodes (default: all that fit)")
    mixp.add_argument("--out", required=True, help="output .npz")
    mixp.add_argument("--force", action="store_true", help="overwrite an existing dataset")
    mixp.set_defaults(func=_cmd_datasets_mix)
    listp = dsub.add_parser("list", help="list datasets (default: the shipped ones)")
    listp.add_argument("dir", nargs="?", default=None, help="directory to scan (default: the shipped datasets/)")
    listp.set_defaults(func=_cmd_datasets_list)
    info = dsub.add_parser("info", help="a dataset's card, plus statistics recomputed from its arrays")
    info.add_argument("path", help="dataset .npz")
    info.set_defaults(func=_cmd_datasets_info)

    tr = sub.add_parser("train", help="train gcsl, wgcsl, gofar, amlag or rbsl on a dataset mixture")
    tr.add_argument("--algo", help="gcsl, wgcsl, gofar, amlag or rbsl")
    tr.add_argument("--task", help="reach, push, pickandplace or slide")
    tr.add_argument("--mix", help="expert-random mixture, e.g. 0.5-0.5")
    tr.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    tr.add_argument("--preset", default="tiny", help="smoke, tiny (default) or paper")
    tr.add_argument("--variant", default="paper", help="paper (default) or release")
    tr.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override a config field")
    tr.add_argument("--out", help="new run directory")
    tr.add_argument("--data-dir", default=None, help="dataset folder (default: the shipped datasets/)")
    tr.add_argument("--resume", default=None, metavar="DIR", help="continue a killed run")
    tr.set_defaults(func=_cmd_train)

    ev = sub.add_parser("eval", help="evaluate a run's final and best checkpoints")
    ev.add_argument("run_dir", help="run directory")
    ev.add_argument("--episodes", type=_positive_int, default=100, help="episodes (default 100)")
    ev.add_argument("--limit", type=float, default=None, help="constraint limit l for switching (violations/episode)")
    ev.add_argument("--no-recovery", action="store_true", help="RbSL: act with pi_g only (ablation)")
    ev.add_argument("--json", action="store_true", help="print JSON")
    ev.set_defaults(func=_cmd_eval)

    sw = sub.add_parser("sweep", help="a grid of runs on a process pool (finished runs skipped, others resumed)")
    sw.add_argument("--algos", default="gcsl,wgcsl,gofar,amlag,rbsl", help="comma-separated algorithms")
    sw.add_argument("--tasks", default="push", help="comma-separated tasks")
    sw.add_argument("--mixes", default="0.5-0.5", help="comma-separated mixtures")
    sw.add_argument("--seeds", default="0,1,2", help="comma-separated seeds")
    sw.add_argument("--preset", default="tiny", help="smoke, tiny or paper")
    sw.add_argument("--variant", default="paper", help="paper or release")
    sw.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="override a config field")
    sw.add_argument("--workers", type=_positive_int, default=2, help="parallel runs (default 2)")
    sw.add_argument("--data-dir", default=None, help="dataset folder (default: the shipped datasets/)")
    sw.add_argument("--out", required=True, help="folder for the run directories")
    sw.set_defaults(func=_cmd_sweep)

    tb = sub.add_parser("table", help="Table I layout of the finished runs below a folder, beside the paper's")
    tb.add_argument("root", help="folder holding run directories")
    tb.add_argument("--which", choices=["final", "best"], default="final", help="final (default) or best evaluation")
    tb.set_defaults(func=_cmd_table)

    cv = sub.add_parser("curve", help="a run's learning curve: every periodic evaluation, then the final one")
    cv.add_argument("run_dirs", nargs="+", metavar="DIR", help="run directories")
    cv.set_defaults(func=_cmd_curve)

    demo = sub.add_parser("demo", help="the README's main job: a tour, then WGCSL vs RbSL on shipped data")
    demo.add_argument("--task", default="reach", help="task for the training part (default reach)")
    demo.add_argument("--mix", default="0.1-0.9", help="mixture (default 0.1-0.9, a cell of the paper's Table I)")
    demo.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    demo.add_argument("--tour-episodes", type=_positive_int, default=10, help="tour episodes per task and policy")
    demo.add_argument("--out", default="runs/demo", help="where the two runs go (default runs/demo)")
    demo.set_defaults(func=_cmd_demo)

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
