"""``rbsl-lab datasets make|cache|mix|list|info|export|import``: offline datasets and their cards."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING

from rbsl_lab.cli.common import Parser, bounded_int, seed_int

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def _clearance(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH in metres (e.g. 0.01,0.06), got {text!r}") from None
    return lo, hi


def _cmd_make(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rbsl_lab.data import save
    from rbsl_lab.data.collect import CollectConfig, collect, make_command
    from rbsl_lab.data.dataset import check_writable
    from rbsl_lab.envs import get_task
    from rbsl_lab.errors import InvalidOptionError

    if args.policy == "random" and args.noise is not None:  # it would be ignored, and not recorded
        raise InvalidOptionError("--noise is the expert's action noise; --policy random takes none")
    out = Path(args.out)
    check_writable(out, args.force)
    cfg = CollectConfig(
        task=get_task(args.task).name,
        policy=args.policy,
        episodes=args.episodes,
        seed=args.seed,
        noise=0.1 if args.noise is None else args.noise,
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


def _cmd_mix(args: argparse.Namespace) -> int:
    from rbsl_lab.data import load, mix, save
    from rbsl_lab.data.dataset import DatasetError, check_writable
    from rbsl_lab.data.mixtures import parse_mixture

    out = Path(args.out)
    check_writable(out, args.force)
    parse_mixture(args.mixture)  # before any loading
    for flag, given in (("--expert", args.expert), ("--random", args.random)):
        if Path(given).resolve() == out.resolve():
            raise DatasetError(f"{out}: --out names the {flag} input; write the mixture to another file")
    ds = mix(load(args.expert), load(args.random), args.mixture, total=args.episodes, names=(args.expert, args.random))
    card = save(ds, out, force=args.force)
    print(f"wrote {out}: {card['expert_episodes']} expert + {card['random_episodes']} random episodes")
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from rbsl_lab.data.catalog import format_listing, list_datasets, shipped_datasets_dir
    from rbsl_lab.data.dataset import DatasetError

    folder = Path(args.dir) if args.dir else shipped_datasets_dir()
    named = (
        f"{folder}"
        if args.dir
        else f"{folder} (the shipped datasets"
        + (", from RBSL_LAB_DATASETS)" if os.environ.get("RBSL_LAB_DATASETS") else ")")
    )
    if not folder.is_dir():
        raise DatasetError(f"{named}: " + ("not a directory" if folder.exists() else "no such directory"))
    rows = list_datasets(folder)
    print(format_listing(rows))
    failed = [r["file"] for r in rows if "error" in r]
    if failed:
        raise DatasetError(
            f"{folder}: {len(failed)} of {len(rows)} .npz file(s) fail to load: {', '.join(failed)} "
            "(reasons listed above)"
        )
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from rbsl_lab.data import load
    from rbsl_lab.data.catalog import format_info

    print(format_info(load(args.path), Path(args.path)))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from rbsl_lab.data.minari_io import export_minari

    out = Path(args.out)
    dataset_id = export_minari(Path(args.path), out, args.id)
    print(f"wrote the Minari dataset {dataset_id} under {out}/ (MINARI_DATASETS_PATH={out})")
    return 0


def _cmd_import(args: argparse.Namespace) -> int:
    from rbsl_lab.data.minari_io import import_minari

    out = Path(args.out)
    card = import_minari(Path(args.root), args.id, out, force=args.force)
    print(f"wrote {out} ({card['episodes']} episodes of {card['task']}) from the Minari dataset {args.id}")
    return 0


def fill_cache(tasks: list[str], folder: Path | None, workers: int, check: bool = True) -> list[Path]:
    """Build the small preset's missing datasets of ``tasks`` with a progress bar each; check them all."""
    from tqdm import tqdm

    from rbsl_lab.data.cache import CachedDataset, cache_dir, ensure_cached

    bars: list[tqdm[None]] = []

    def start(item: CachedDataset) -> None:
        if bars:
            bars.pop().close()
        bars.append(tqdm(total=item.collect.episodes, desc=f"dataset {item.name}", unit="ep", disable=None))

    try:
        return ensure_cached(
            tasks, folder or cache_dir("small"), workers, on_start=start,
            on_progress=lambda n: bars[-1].update(n), check=check,
        )  # fmt: skip
    finally:
        if bars:
            bars.pop().close()


def _cmd_cache(args: argparse.Namespace) -> int:
    from rbsl_lab.cli.common import task_list
    from rbsl_lab.data.cache import cache_dir, file_sha256

    folder = Path(args.dir) if args.dir else cache_dir("small")
    paths = fill_cache(task_list(args.tasks), folder, args.workers, check=not args.print_checksums)
    if args.print_checksums:
        for path in paths:
            print(f"{file_sha256(path)}  {path.name}")
        return 0
    print(f"{len(paths)} datasets of the small budget in {folder}, each matching its committed checksum")
    return 0


def register(sub: Subparsers) -> None:
    """Add ``datasets`` and its subcommands."""
    datasets = sub.add_parser("datasets", help="make, mix, list and inspect offline datasets")
    dsub = datasets.add_subparsers(dest="datasets_command", required=True, parser_class=Parser)
    make = dsub.add_parser("make", help="collect a dataset with the scripted expert or the random policy")
    make.add_argument("--task", required=True, help="reach, push, pickandplace or slide")
    make.add_argument("--policy", required=True, choices=["expert", "random"])
    make.add_argument("--episodes", type=bounded_int(1, 1_000_000), required=True, help="number of 50-step episodes")
    make.add_argument("--seed", type=seed_int, default=0, help="collection seed (default 0)")
    make.add_argument("--workers", type=bounded_int(1, 256), default=1, help="processes (output does not depend on it)")
    make.add_argument(
        "--noise",
        type=float,
        default=None,
        help="expert's action noise (default 0.1; not for --policy random)",
    )
    make.add_argument("--clearance", type=_clearance, default=(0.01, 0.06), help="expert's detour clearance range")
    make.add_argument("--cost-box", default="paper", choices=["paper", "release"], help="cost region (default paper)")
    make.add_argument("--out", required=True, help="output .npz (its card .json is written beside it)")
    make.add_argument("--force", action="store_true", help="overwrite an existing dataset")
    make.set_defaults(func=_cmd_make)
    cache = dsub.add_parser(
        "cache", help="build the small preset's larger datasets into the local cache (checked against committed sums)"
    )
    cache.add_argument("--tasks", default="all", help="comma-separated tasks or 'all' (default)")
    cache.add_argument(
        "--workers", type=bounded_int(1, 256), default=2, help="processes (output does not depend on it)"
    )
    cache.add_argument("--dir", default=None, help="cache folder (default: $RBSL_LAB_CACHE/datasets/small)")
    cache.add_argument(
        "--print-checksums", action="store_true", help="print each file's sha256 instead of checking it (maintainers)"
    )
    cache.set_defaults(func=_cmd_cache)
    mixp = dsub.add_parser("mix", help="an expert-random mixture of two datasets (e.g. 0.5-0.5)")
    mixp.add_argument("--expert", required=True, help="expert dataset .npz")
    mixp.add_argument("--random", required=True, help="random dataset .npz")
    mixp.add_argument("--mixture", required=True, help="EXPERT-RANDOM shares summing to 1, e.g. 0.2-0.8")
    mixp.add_argument(
        "--episodes", type=bounded_int(1, 10_000_000), default=None, help="episodes (default: all that fit)"
    )
    mixp.add_argument("--out", required=True, help="output .npz")
    mixp.add_argument("--force", action="store_true", help="overwrite an existing dataset")
    mixp.set_defaults(func=_cmd_mix)
    listp = dsub.add_parser("list", help="list datasets (default: the shipped ones)")
    listp.add_argument("dir", nargs="?", default=None, help="directory to scan (default: the shipped datasets/)")
    listp.set_defaults(func=_cmd_list)
    info = dsub.add_parser("info", help="a dataset's card, plus statistics recomputed from its arrays")
    info.add_argument("path", help="dataset .npz")
    info.set_defaults(func=_cmd_info)
    export = dsub.add_parser("export", help="write a dataset in another format (Minari)")
    export.add_argument("path", help="dataset .npz")
    export.add_argument("--format", required=True, choices=["minari"], help="minari (needs rbsl_lab[minari])")
    export.add_argument("--out", required=True, help="Minari root folder (what MINARI_DATASETS_PATH names)")
    export.add_argument("--id", default=None, help="Minari dataset id (default rbsl_lab/<EnvName>/<file stem>-v0)")
    export.set_defaults(func=_cmd_export)
    imp = dsub.add_parser("import", help="read a dataset that 'export' wrote back into rbsl_lab's format")
    imp.add_argument("root", help="Minari root folder")
    imp.add_argument("--format", required=True, choices=["minari"], help="minari (needs rbsl_lab[minari])")
    imp.add_argument("--id", required=True, help="Minari dataset id, e.g. rbsl_lab/FetchPushObstacle/push_expert-v0")
    imp.add_argument("--out", required=True, help="output .npz (its card .json is written beside it)")
    imp.add_argument("--force", action="store_true", help="overwrite an existing dataset")
    imp.set_defaults(func=_cmd_import)
