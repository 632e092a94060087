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


class MinariMissingError(RbslError):
    """Minari (or its HDF5 backend) is not installed."""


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

    Args:
        path: A dataset ``.npz`` (its card beside it); loaded and validated first.
        root: The Minari root folder (created if needed).
        dataset_id: Minari id (default :func:`default_dataset_id`).

    Returns:
        The dataset id.

    Raises:
        DatasetError: ``path`` is not a valid dataset, or the id exists under ``root`` already.
        MinariMissingError: Minari is not installed.
    """
    minari = _minari()
    import gymnasium as gym
    from minari.data_collector.episode_buffer import EpisodeBuffer

    import rbsl_lab.envs  # noqa: F401  (registers the tasks, for the spec)

    ds = load(path)
    card = json.loads(card_path(path).read_text())
    dataset_id = dataset_id or default_dataset_id(path, ds.task)
    if (root / dataset_id).exists():
        raise DatasetError(f"{root / dataset_id}: a Minari dataset {dataset_id!r} exists already under {root}")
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
    root.mkdir(parents=True, exist_ok=True)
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
    return dataset_id


def read_minari(root: Path, dataset_id: str) -> tuple[EpisodeDataset, dict[str, Any]]:
    """The rbsl_lab dataset and card inside the Minari dataset ``dataset_id`` under ``root``.

    Raises:
        DatasetError: no such dataset, not one rbsl_lab wrote, or arrays that fail validation or
            do not match the card's checksum.
        MinariMissingError: Minari is not installed.
    """
    from minari.dataset.minari_storage import MinariStorage

    _minari()
    data = root / dataset_id / "data"
    if not data.exists():
        raise DatasetError(f"{data}: no Minari dataset {dataset_id!r} under {root}")
    storage = MinariStorage.read(data)
    card = storage.metadata.get(CARD_KEY)
    if not isinstance(card, dict):
        raise DatasetError(f"{data}: not a dataset rbsl_lab exported (no {CARD_KEY} in its metadata)")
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
