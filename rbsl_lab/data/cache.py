"""The larger datasets of the ``small`` budget: built on demand into a local cache, checked by checksum.

The shipped ``datasets/`` hold 500 episodes per task and policy, enough for the tiny preset on
ReachObstacle and for nothing else (REFERENCE section 7). The ``small`` preset learns on all
four tasks from more data: per task an expert and a random dataset of :data:`SMALL_EPISODES`
episodes each, collected with the same scripted expert and seeds of their own. They are too
large to commit (about 15 MB an expert file), so ``rbsl-lab datasets cache`` builds them into
:func:`cache_dir` (``$RBSL_LAB_CACHE``, else ``~/.cache/rbsl_lab``), deterministically (the worker
count does not change the bytes), and compares each ``.npz`` with the checksum committed in
``rbsl_lab/reference/small_datasets.sha256``. ``rbsl-lab sweep --preset small`` builds whatever
is missing before it trains; ``train --preset small`` reads the cache and says how to fill it.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from rbsl_lab.data.collect import CollectConfig, collect, make_command
from rbsl_lab.data.dataset import DatasetError, save
from rbsl_lab.envs.tasks import TASKS

#: Episodes per task and policy in the ``small`` budget's datasets.
SMALL_EPISODES = 2000
#: Collection seeds of the ``small`` datasets (the shipped ones use 0 and 1).
SMALL_SEEDS: dict[str, int] = {"expert": 10, "random": 11}


@dataclass(frozen=True)
class CachedDataset:
    """One dataset of a budget.

    Attributes:
        name: File name, ``<task>_<policy>.npz``.
        collect: How it is collected.
        sha256: The committed checksum of its ``.npz`` (``None`` until one is committed).
    """

    name: str
    collect: CollectConfig
    sha256: str | None


def cache_dir(budget: str = "small") -> Path:
    """Where a budget's datasets live: ``$RBSL_LAB_CACHE/datasets/<budget>`` (default ``~/.cache/rbsl_lab``)."""
    root = os.environ.get("RBSL_LAB_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "rbsl_lab"
    return base / "datasets" / budget


def committed_checksums() -> dict[str, str]:
    """``file name -> sha256`` from ``rbsl_lab/reference/small_datasets.sha256`` (``sha256sum`` format)."""
    text = resources.files("rbsl_lab.reference").joinpath("small_datasets.sha256").read_text()
    out = {}
    for line in text.splitlines():
        if line.strip() and not line.startswith("#"):
            digest, name = line.split()
            out[name] = digest
    return out


def small_datasets(tasks: list[str] | None = None) -> list[CachedDataset]:
    """The ``small`` budget's datasets for ``tasks`` (default all four), expert then random per task."""
    sums = committed_checksums()
    out = []
    for task in tasks or list(TASKS):
        for policy in ("expert", "random"):
            cfg = CollectConfig(task=task, policy=policy, episodes=SMALL_EPISODES, seed=SMALL_SEEDS[policy])
            name = f"{task}_{policy}.npz"
            out.append(CachedDataset(name, cfg, sums.get(name)))
    return out


def missing_datasets(tasks: list[str] | None = None, folder: Path | None = None) -> list[str]:
    """File names of the ``small`` datasets of ``tasks`` not yet in ``folder`` (default :func:`cache_dir`)."""
    folder = folder or cache_dir()
    return [item.name for item in small_datasets(tasks) if not (folder / item.name).exists()]


def file_sha256(path: Path) -> str:
    """The hex SHA-256 of a file."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def verify(item: CachedDataset, folder: Path) -> None:
    """Raise :class:`DatasetError` unless ``folder/item.name`` matches its committed checksum."""
    path = folder / item.name
    if item.sha256 is None:
        raise DatasetError(f"{path}: no committed checksum for {item.name} (rbsl_lab/reference/small_datasets.sha256)")
    got = file_sha256(path)
    if got != item.sha256:
        raise DatasetError(
            f"{path}: checksum {got[:12]}... differs from the committed {item.sha256[:12]}... "
            "(delete it and run 'rbsl-lab datasets cache' again)"
        )


def ensure_cached(
    tasks: list[str] | None = None,
    folder: Path | None = None,
    workers: int = 1,
    on_start: Callable[[CachedDataset], None] | None = None,
    on_progress: Callable[[int], None] | None = None,
    check: bool = True,
) -> list[Path]:
    """Build the missing ``small`` datasets of ``tasks`` and verify every one.

    Args:
        tasks: Short task names (default all four).
        folder: The cache folder (default :func:`cache_dir`).
        workers: Collection processes (the bytes do not depend on it).
        on_start: Called before a dataset is collected.
        on_progress: Called with the episodes just collected.
        check: Verify each file against its committed checksum (``False`` only to record the
            checksums of a new budget: ``rbsl-lab datasets cache --print-checksums``).

    Returns:
        The paths of the datasets, expert then random per task.

    Raises:
        DatasetError: a file present or just built differs from its committed checksum.
    """
    folder = folder or cache_dir()
    paths = []
    for item in small_datasets(tasks):
        path = folder / item.name
        if not path.exists():
            if on_start is not None:
                on_start(item)
            folder.mkdir(parents=True, exist_ok=True)
            command = make_command(item.collect, str(path))
            ds = collect(item.collect, workers=workers, on_progress=on_progress, command=command)
            save(ds, path)
        if check:
            verify(item, folder)
        paths.append(path)
    return paths
