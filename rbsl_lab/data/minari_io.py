"""rbsl_lab datasets as Minari datasets and back, exactly.

``export_minari(path, root)`` writes the dataset ``path`` (``.npz`` + card) as the Minari dataset
``rbsl_lab/<EnvName>/<stem>-v0`` under the Minari root ``root`` (what ``MINARI_DATASETS_PATH``
names), e.g. ``datasets/push_expert.npz`` -> ``rbsl_lab/FetchPushObstacle/push_expert-v0`` in
``root/rbsl_lab/FetchPushObstacle/push_expert-v0/data/``. Each of the ``N`` episodes becomes one
Minari episode of ``T = 50`` steps:

=============================== ================= ==========================================
Minari field                    shape             from
=============================== ================= ==========================================
``observations["observation"]`` (T+1, obs_dim)    ``o``
``observations["achieved_goal"]`` (T+1, 3)        ``ag``
``observations["desired_goal"]`` (T+1, 3)         ``g`` (its last row repeated for ``s_T``)
``actions``                     (T, 4)            ``u``
``rewards``                     (T,)              ``r`` (the paper's 0/1 reward)
``terminations``                (T,)              all false (the tasks never terminate)
``truncations``                 (T,)              true at the last step (the time limit)
``infos["cost"]``               (T+1,)            0 at the reset, then ``c`` (cost of s_{t+1})
``seed`` (episode)              int               ``seed``: the reset seed that rebuilds the scene
episode metadata                                  ``rbsl_lab_source`` (0 expert, 1 random),
                                                  ``rbsl_lab_obstacle`` (3,) float32
=============================== ================= ==========================================

The environment spec is the task's Gymnasium spec (with ``cost_box`` where the data used the
release's box): ``minari.load_dataset(id).recover_environment()`` makes the task once ``rbsl_lab``
is imported. The dataset's card is kept whole in the Minari metadata (``rbsl_lab_card``), so
``import_minari`` writes back the same arrays and the same card, byte for byte, and checks them
(rewards and costs against the task's functions, the checksum against the card) as ``load`` does.

Needs ``minari`` with its HDF5 backend (``pip install 'rbsl_lab[minari]'``), imported only here.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from rbsl_lab.data.dataset import (
    _DERIVED_CARD_KEYS,
    DatasetError,
    EpisodeDataset,
    _check_card,
    card_path,
    check_writable,
    content_sha256,
    load,
    validate,
    write_pair,
)
from rbsl_lab.envs.tasks import get_task
from rbsl_lab.errors import RbslError

#: Namespace of every dataset id rbsl_lab writes.
NAMESPACE = "rbsl_lab"

#: Key of the Minari metadata that holds the rbsl_lab card.
CARD_KEY = "rbsl_lab_card"

#: A Minari dataset id as rbsl_lab writes it: ``namespace/name-vN`` (the namespace may nest,
#: ``rbsl_lab/FetchPushObstacle/push_expert-v0``); letters, digits, ``_`` and ``-`` only, so an
#: id is always a relative path below the Minari root (no ``..``, no leading ``/``).
DATASET_ID_RE = re.compile(r"(?:[-\w]+/)+[-\w]+-v\d+", re.ASCII)

#: Room an export needs beyond the arrays' bytes: HDF5 groups and attributes per episode
#: (measured: 8 Reach episodes take 256 KB, ~26 KB an episode beyond the arrays) and the metadata, with a margin.
EPISODE_OVERHEAD_BYTES = 40_000
BASE_OVERHEAD_BYTES = 1_000_000


class MinariMissingError(RbslError):
    """Minari (or its HDF5 backend) is not installed."""


def check_dataset_id(dataset_id: str, root: Path) -> Path:
    """The folder a Minari id names under ``root``; refuses ids that are not ``namespace/name-vN`` or leave ``root``.

    Raises:
        DatasetError: naming the id and the form expected.
    """
    if not DATASET_ID_RE.fullmatch(dataset_id):
        raise DatasetError(
            f"--id {dataset_id!r}: not a Minari dataset id of the form namespace/name-vN "
            "(letters, digits, _ and - between the slashes; e.g. rbsl_lab/FetchPushObstacle/push_expert-v0)"
        )
    target = root / dataset_id
    base = root.resolve()
    if not target.resolve().is_relative_to(base):  # a symbolic link inside the root that points out of it
        raise DatasetError(f"--id {dataset_id!r}: {target} leads out of --out {root} (through a symbolic link)")
    return target


def export_size(ds: EpisodeDataset) -> int:
    """Bytes an export of ``ds`` needs on disk, at most (the arrays uncompressed plus HDF5's overhead)."""
    arrays = sum(int(a.nbytes) for a in ds.arrays().values())
    extra_goal_row = int(ds.g[:, :1].nbytes)  # desired_goal gets s_T's row
    cost_row = ds.n_episodes * 4
    return arrays + extra_goal_row + cost_row + ds.n_episodes * EPISODE_OVERHEAD_BYTES + BASE_OVERHEAD_BYTES


def _free_bytes(folder: Path) -> int:
    from rbsl_lab.paths import nearest_existing

    return int(shutil.disk_usage(nearest_existing(folder)).free)


def default_dataset_id(path: Path, task: str) -> str:
    """``rbsl_lab/<EnvName>/<file stem>-v0``, e.g. ``rbsl_lab/FetchPushObstacle/push_expert-v0``."""
    env_name = get_task(task).env_id.split("/")[-1].rsplit("-v", 1)[0]
    return f"{NAMESPACE}/{env_name}/{path.stem}-v0"


def _minari() -> Any:
    try:
        import h5py  # noqa: F401
        import minari
    except ImportError as e:
        raise MinariMissingError(
            f"Minari export and import need minari with HDF5 ({e}); install: pip install 'rbsl_lab[minari]'"
        ) from None
    return minari


@contextmanager
def _root(root: Path) -> Iterator[None]:
    """Point Minari at ``root`` (its ``MINARI_DATASETS_PATH``) for the duration."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root.resolve())
    try:
        yield
    finally:
        if old is None:
            del os.environ["MINARI_DATASETS_PATH"]
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def _spaces(ds: EpisodeDataset) -> tuple[Any, Any]:
    from gymnasium import spaces

    obs = spaces.Dict(
        {
            "observation": spaces.Box(-np.inf, np.inf, (int(ds.o.shape[2]),), np.float32),
            "achieved_goal": spaces.Box(-np.inf, np.inf, (3,), np.float32),
            "desired_goal": spaces.Box(-np.inf, np.inf, (3,), np.float32),
        }
    )
    return obs, spaces.Box(-1.0, 1.0, (int(ds.u.shape[2]),), np.float32)


def export_minari(path: Path, root: Path, dataset_id: str | None = None) -> str:
    """Write the rbsl_lab dataset ``path`` as a Minari dataset under the Minari root ``root``.

    Every input is checked before anything is written: the id (``namespace/name-vN``, below
    ``root``), ``root`` (a folder, or one that can be made), the dataset, an existing dataset of
    that id, and the free space. Minari writes into a temporary root beside the real one
    (``root/.rbsl_lab-export-<pid>.tmp``), moved into place by one rename at the end; a failed
    write (a full disk) removes it and every folder the export made, so a retry meets no
    half-written dataset.

    Args:
        path: A dataset ``.npz`` (its card beside it); loaded and validated first.
        root: The Minari root folder (created if needed).
        dataset_id: Minari id (default :func:`default_dataset_id`).

    Returns:
        The dataset id.

    Raises:
        DatasetError: a bad id, ``path`` is not a valid dataset, the id exists under ``root``
            already, too little free space, or the write failed (one line saying which path
            and why; nothing is left behind).
        InvalidOptionError: ``root`` is a file or lies below one, or is not writable.
        MinariMissingError: Minari is not installed.
    """
    from rbsl_lab.paths import check_folder_target, nearest_existing

    if dataset_id is not None:
        check_dataset_id(dataset_id, root)  # before anything is loaded
    check_folder_target(root, "--out")
    _minari()
    ds = load(path)
    dataset_id = dataset_id or default_dataset_id(path, ds.task)
    target = check_dataset_id(dataset_id, root)
    if target.exists() or target.is_symlink():
        raise DatasetError(f"{target}: a Minari dataset {dataset_id!r} exists already under {root}")
    need, free = export_size(ds), _free_bytes(root)
    if free < need:
        raise DatasetError(
            f"{nearest_existing(root)}: not enough free space for the Minari dataset {dataset_id!r} "
            f"({free / 1e6:.1f} MB free, {need / 1e6:.1f} MB needed); nothing was written"
        )
    made = _missing_folders(root)
    tmp_root = root / f".rbsl_lab-export-{os.getpid()}.tmp"
    try:
        root.mkdir(parents=True, exist_ok=True)
        tmp_root.mkdir()
        _write_in_child(path, tmp_root, dataset_id)
        _move_into_place(tmp_root, root, dataset_id)
    except BaseException as exc:
        _remove_quietly(tmp_root)
        for folder in reversed(made):
            _remove_quietly(folder)
        if isinstance(exc, RbslError | KeyboardInterrupt | SystemExit):
            raise
        if not isinstance(exc, Exception):
            raise
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else f"{type(exc).__name__}: {exc}"
        if isinstance(exc, OSError) and exc.errno == 28:
            reason = "no space left on the device"
        raise DatasetError(
            f"{target}: the Minari export failed ({_one_line(reason)}); nothing was left under {root}"
        ) from None
    finally:
        _remove_quietly(tmp_root)
    return dataset_id


def _write_in_child(path: Path, tmp_root: Path, dataset_id: str) -> None:
    """Run :func:`_write` in a child process; one clear error if it fails, even by a crash.

    HDF5 meeting a full disk prints hundreds of lines of its error stack and h5py then crashes
    the process (a segmentation fault, seen on a full tmpfs): in a child, the parent survives to
    remove the half-written files and say in one line what happened.

    Raises:
        DatasetError: the child failed; the reason says "no space left" when it was the disk.
    """
    import subprocess
    import sys

    args = json.dumps({"path": str(path.resolve()), "root": str(tmp_root.resolve()), "id": dataset_id})
    code = "import sys; from rbsl_lab.data.minari_io import _write_main; _write_main(sys.argv[1])"
    proc = subprocess.run([sys.executable, "-c", code, args], capture_output=True, text=True, errors="replace")
    if proc.returncode == 0:
        return
    text = proc.stderr
    if "No space left" in text or "errno = 28" in text or "ENOSPC" in text:
        reason = "no space left on the device"
    else:
        last = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
        died = f"the writer died with signal {-proc.returncode}" if proc.returncode < 0 else "the writer failed"
        reason = f"{died}: {last[-1]}" if last else died
    raise DatasetError(
        f"{tmp_root.parent / dataset_id}: the Minari export failed ({_one_line(reason)}); "
        f"nothing was left under {tmp_root.parent}"
    )


def _write_main(args: str) -> None:
    """The child's entry point (see :func:`_write_in_child`): exit 0 once the dataset is written."""
    a = json.loads(args)
    _write(Path(a["path"]), Path(a["root"]), str(a["id"]))


def _write(path: Path, root: Path, dataset_id: str) -> None:
    """Write the dataset ``path`` as the Minari dataset ``dataset_id`` under ``root`` (checked by the caller)."""
    minari = _minari()
    import gymnasium as gym
    from minari.data_collector.episode_buffer import EpisodeBuffer

    import rbsl_lab.envs  # noqa: F401  (registers the tasks, for the spec)

    ds = load(path)
    card = json.loads(card_path(path).read_text())
    spec = gym.spec(ds.spec.env_id)
    if ds.cost_box != "paper":
        spec = dataclasses.replace(spec, kwargs={**spec.kwargs, "cost_box": ds.cost_box})
    obs_space, act_space = _spaces(ds)
    t = ds.horizon
    buffers = []
    for i in range(ds.n_episodes):
        trunc = np.zeros(t, dtype=np.bool_)
        trunc[-1] = True
        buffers.append(
            EpisodeBuffer(
                id=i,
                seed=int(ds.seed[i]),
                observations={
                    "observation": ds.o[i],
                    "achieved_goal": ds.ag[i],
                    "desired_goal": np.concatenate([ds.g[i], ds.g[i, -1:]]),
                },
                actions=ds.u[i],
                rewards=ds.r[i],
                terminations=np.zeros(t, dtype=np.bool_),
                truncations=trunc,
                infos={"cost": np.concatenate([np.zeros(1, np.float32), ds.c[i]])},
            )
        )
    with _root(root), warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=UserWarning, module=r"minari\.")  # no author e-mail
        minari.create_dataset_from_buffers(
            dataset_id,
            buffers,
            env=spec,
            eval_env=spec,
            algorithm_name=f"rbsl_lab {card.get('policy', 'mixture')}",
            author={"rbsl_lab"},
            code_permalink="rbsl_lab " + str(card.get("package_version", "")),
            observation_space=obs_space,
            action_space=act_space,
            description=f"rbsl_lab dataset {path.name}: {card.get('command', 'no command recorded')}",
            data_format="hdf5",
            jpeg_encoding=False,
        )
        dataset = minari.load_dataset(dataset_id)
        storage = dataset.storage
        storage.update_metadata({CARD_KEY: card})
        storage.update_episode_metadata(
            {"rbsl_lab_source": np.int8(ds.source[i]), "rbsl_lab_obstacle": ds.obstacle[i]}
            for i in range(ds.n_episodes)
        )


def _one_line(text: str) -> str:
    return " ".join(text.split())[:300]


def _missing_folders(folder: Path) -> list[Path]:
    """``folder`` and its ancestors that do not exist yet, outermost first."""
    out = []
    while not folder.exists() and not folder.is_symlink() and folder != folder.parent:
        out.append(folder)
        folder = folder.parent
    return out[::-1]


def _remove_quietly(path: Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink(missing_ok=True)
    elif path.is_dir():
        shutil.rmtree(path, ignore_errors=True)


def _move_into_place(tmp_root: Path, root: Path, dataset_id: str) -> None:
    """Rename the dataset Minari wrote under ``tmp_root`` into ``root``: its outermost folder not yet there.

    Namespace folders that exist under ``root`` already are kept (a namespace's metadata file
    Minari wrote is added where one is missing); the first missing level moves whole.
    """
    from minari.namespace import NAMESPACE_METADATA_FILENAME

    parts = dataset_id.split("/")
    for depth in range(1, len(parts) + 1):
        rel = Path(*parts[:depth])
        if not (root / rel).exists():
            os.rename(tmp_root / rel, root / rel)
            return
        meta = tmp_root / rel / NAMESPACE_METADATA_FILENAME
        if depth < len(parts) and meta.exists() and not (root / rel / NAMESPACE_METADATA_FILENAME).exists():
            shutil.copy2(meta, root / rel / NAMESPACE_METADATA_FILENAME)
    raise DatasetError(f"{root / dataset_id}: a Minari dataset {dataset_id!r} appeared under {root} meanwhile")


def read_minari(root: Path, dataset_id: str) -> tuple[EpisodeDataset, dict[str, Any]]:
    """The rbsl_lab dataset and card inside the Minari dataset ``dataset_id`` under ``root``.

    Raises:
        DatasetError: no such dataset, not one rbsl_lab wrote, or arrays that fail validation or
            do not match the card's checksum.
        MinariMissingError: Minari is not installed.
    """
    _minari()
    from minari.dataset.minari_storage import MinariStorage

    check_dataset_id(dataset_id, root)
    data = root / dataset_id / "data"
    if not data.is_dir():
        raise DatasetError(f"{data}: no Minari dataset {dataset_id!r} under {root}")
    meta_file = data / "metadata.json"
    try:
        json.loads(meta_file.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DatasetError(f"{meta_file}: not readable JSON ({type(exc).__name__}): a damaged Minari dataset") from None
    try:
        storage = MinariStorage.read(data)
        card = storage.metadata.get(CARD_KEY)
    except Exception as exc:  # Minari and h5py raise many kinds (KeyError, OSError, ValueError...)
        raise DatasetError(
            f"{data}: not a readable Minari dataset ({type(exc).__name__}: {_one_line(str(exc))})"
        ) from None
    if not isinstance(card, dict):
        raise DatasetError(f"{data}: not a dataset rbsl_lab exported (no {CARD_KEY} in its metadata)")
    card = _check_card(card, meta_file)
    try:
        get_task(card["task"])
    except RbslError as exc:
        raise DatasetError(f"{meta_file}: the card's task: {exc}") from None
    try:
        n = storage.total_episodes
        episodes = list(storage.get_episodes(range(n)))
        meta = list(storage.get_episode_metadata(range(n)))
        arrays = {
            "o": np.stack([e["observations"]["observation"] for e in episodes]),
            "ag": np.stack([e["observations"]["achieved_goal"] for e in episodes]),
            "g": np.stack([e["observations"]["desired_goal"][:-1] for e in episodes]),
            "u": np.stack([e["actions"] for e in episodes]),
            "r": np.stack([e["rewards"] for e in episodes]),
            "c": np.stack([e["infos"]["cost"][1:] for e in episodes]),
            "source": np.array([m["rbsl_lab_source"] for m in meta], dtype=np.int8),
            "obstacle": np.stack([np.asarray(m["rbsl_lab_obstacle"]) for m in meta]),
            "seed": np.array([m["seed"] for m in meta], dtype=np.int64),
        }
    except Exception as exc:  # a damaged HDF5 file or episode metadata
        raise DatasetError(
            f"{data}: its episodes do not read as rbsl_lab exported them ({type(exc).__name__}: {_one_line(str(exc))})"
        ) from None
    spec = get_task(str(card["task"]))
    keep = {k: v for k, v in card.items() if k not in _DERIVED_CARD_KEYS}
    ds = EpisodeDataset(task=spec.name, cost_box=str(card["cost_box"]), meta=keep, **arrays)
    validate(ds, name=str(data))
    if content_sha256(ds.arrays()) != card["sha256"]:
        raise DatasetError(f"{data}: checksum mismatch: the arrays are not the ones its card describes")
    return ds, card


def import_minari(root: Path, dataset_id: str, out: Path, *, force: bool = False) -> dict[str, Any]:
    """Write the Minari dataset ``dataset_id`` (under ``root``) as the rbsl_lab dataset ``out``.

    The arrays and the card come back as they were exported (the same bytes as the original
    ``.npz`` and ``.json``); both files are written atomically.

    Returns:
        The card.

    Raises:
        DatasetError: as :func:`read_minari`; ``out`` does not end in ``.npz``; ``out`` or its
            card exists and ``force`` is false.
    """
    check_writable(out, force)
    ds, card = read_minari(root, dataset_id)
    write_pair(ds.arrays(), card, out, force=force)
    return card
