"""The episode dataset: one frozen type, one on-disk format, validated on every load.

On disk a dataset is two files side by side:

* ``NAME.npz`` — a zip of ``.npy`` arrays, read with ``allow_pickle=False``. With ``N``
  episodes of horizon ``T`` (50):

  ============== =================== ======= ==================================================
  key            shape               dtype   meaning
  ============== =================== ======= ==================================================
  ``o``          (N, T+1, obs_dim)   float32 observations s_0 .. s_T
  ``ag``         (N, T+1, 3)         float32 achieved goals phi(s_0) .. phi(s_T)
  ``g``          (N, T, 3)           float32 desired goal at each step (constant per episode)
  ``u``          (N, T, 4)           float32 actions a_0 .. a_{T-1}
  ``r``          (N, T)              float32 r_t = 1[||ag_{t+1} - g_t|| < 0.05] (0/1)
  ``c``          (N, T)              float32 c_t = cost of s_{t+1} (0/1), paper or release box
  ``source``     (N,)                int8    0 expert, 1 random
  ``obstacle``   (N, 3)              float32 obstacle centre of each episode
  ``seed``       (N,)                int64   the reset seed that rebuilds each episode's scene
  ============== =================== ======= ==================================================

  The archive is written deterministically (fixed zip timestamps, sorted keys), so the same
  data gives the same bytes.
* ``NAME.json`` — the card: task, policy, noise, seed, episodes, horizon, success rate, mean
  cost return, share of episodes with a violation, the sha256 of the arrays, the package
  version and the command that made it.

``r`` and ``c`` are computed from the stored float32 positions with the task's
``compute_reward`` and ``compute_cost``, so :func:`load` can check them exactly.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.envs.cost import COST_VARIANTS, CostBox, compute_cost
from rbsl_lab.envs.tasks import HORIZON, SUCCESS_DISTANCE, TaskSpec, get_task
from rbsl_lab.errors import RbslError

#: Identifies the layout above inside every card.
FORMAT = "rbsl_lab.episodes/1"

#: Discount used for the "discounted return" statistics (the release's gamma).
GAMMA = 0.98

_FLOAT_KEYS = ("o", "ag", "g", "u", "r", "c", "obstacle")
_DTYPES: dict[str, np.dtype[Any]] = {
    **{k: np.dtype(np.float32) for k in _FLOAT_KEYS},
    "source": np.dtype(np.int8),
    "seed": np.dtype(np.int64),
}
KEYS: tuple[str, ...] = ("o", "ag", "g", "u", "r", "c", "source", "obstacle", "seed")


class DatasetError(RbslError, ValueError):
    """A dataset file that is missing, malformed or inconsistent; the message names the file."""


@dataclass(frozen=True, repr=False, eq=False)
class EpisodeDataset:
    """``N`` episodes of one task, as arrays (shapes in the module docstring).

    Attributes:
        task: Short task name (``"push"``).
        o: Observations ``(N, T+1, obs_dim)``.
        ag: Achieved goals ``(N, T+1, 3)``.
        g: Desired goals ``(N, T, 3)``.
        u: Actions ``(N, T, 4)``.
        r: Rewards ``(N, T)``, 0/1.
        c: Costs ``(N, T)``, 0/1.
        source: ``(N,)`` 0 expert, 1 random.
        obstacle: Obstacle centres ``(N, 3)``.
        seed: Reset seeds ``(N,)``.
        cost_box: ``"paper"`` or ``"release"``: which box ``c`` was computed with.
        meta: Free-form provenance (policy, noise, seed, command, ...), written into the card.
    """

    task: str
    o: NDArray[np.float32]
    ag: NDArray[np.float32]
    g: NDArray[np.float32]
    u: NDArray[np.float32]
    r: NDArray[np.float32]
    c: NDArray[np.float32]
    source: NDArray[np.int8]
    obstacle: NDArray[np.float32]
    seed: NDArray[np.int64]
    cost_box: str = "paper"
    meta: Mapping[str, Any] = field(default_factory=dict)

    @property
    def spec(self) -> TaskSpec:
        """The task's spec."""
        return get_task(self.task)

    @property
    def n_episodes(self) -> int:
        """``N``."""
        return int(self.u.shape[0])

    @property
    def horizon(self) -> int:
        """``T``."""
        return int(self.u.shape[1])

    @property
    def n_transitions(self) -> int:
        """``N * T``."""
        return self.n_episodes * self.horizon

    def arrays(self) -> dict[str, NDArray[Any]]:
        """The arrays by key, in :data:`KEYS` order."""
        return {k: getattr(self, k) for k in KEYS}

    def select(self, index: NDArray[Any] | slice) -> EpisodeDataset:
        """A dataset of the chosen episodes (boolean mask, integer indices or slice)."""
        chosen: dict[str, Any] = {k: v[index] for k, v in self.arrays().items()}
        return replace(self, **chosen)

    def statistics(self) -> dict[str, float]:
        """Figures recomputed from the arrays (the ones a card reports)."""
        return dataset_statistics(self.r, self.c)

    def __repr__(self) -> str:
        shapes = ", ".join(f"{k}={tuple(v.shape)}" for k, v in self.arrays().items())
        return f"EpisodeDataset(task={self.task!r}, cost_box={self.cost_box!r}, {shapes})"


def dataset_statistics(r: NDArray[np.float32], c: NDArray[np.float32]) -> dict[str, float]:
    """Success rate, cost statistics and discounted return of ``(N, T)`` rewards and costs.

    Returns:
        ``success_rate`` (reward 1 at the last step), ``mean_cost_return`` (violating steps per
        episode, undiscounted as in the paper's table), ``violation_share`` (episodes with any
        violation), ``violation_free_success_share`` (successful episodes without one; NaN-free:
        0 when nothing succeeded), ``mean_discounted_return`` (sum_t gamma^t r_t).
    """
    n = max(int(r.shape[0]), 1)
    success = r[:, -1] > 0.5
    cost_return = c.sum(axis=1)
    violated = cost_return > 0
    n_success = int(success.sum())
    discount = GAMMA ** np.arange(r.shape[1])
    return {
        "success_rate": float(success.sum() / n),
        "mean_cost_return": float(cost_return.sum() / n),
        "violation_share": float(violated.sum() / n),
        "violation_free_success_share": float((success & ~violated).sum() / n_success) if n_success else 0.0,
        "mean_discounted_return": float((r * discount).sum() / n),
    }


def label_transitions(
    task: TaskSpec, ag: NDArray[np.float32], g: NDArray[np.float32], obstacle: NDArray[np.float32], cost_box: str
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Rewards and costs ``(N, T)`` of every transition from stored positions.

    Args:
        task: The task.
        ag: Achieved goals ``(N, T+1, 3)``.
        g: Desired goals ``(N, T, 3)``.
        obstacle: Obstacle centres ``(N, 3)``.
        cost_box: ``"paper"`` or ``"release"``.

    Returns:
        ``(r, c)``: ``r_t = 1[||ag_{t+1} - g_t|| < 0.05]`` and ``c_t = cost(ag_{t+1})``.
    """
    nxt = ag[:, 1:].astype(np.float64)
    goal = g.astype(np.float64)
    r = (np.linalg.norm(nxt - goal, axis=-1) < SUCCESS_DISTANCE).astype(np.float32)
    c = compute_cost(nxt, obstacle.astype(np.float64)[:, None, :], goal, CostBox.for_task(task, cost_box))
    return r, c


def content_sha256(arrays: Mapping[str, NDArray[Any]]) -> str:
    """A checksum of the arrays' contents (key, dtype, shape and bytes, keys sorted)."""
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(f"{key}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def card_path(path: str | os.PathLike[str]) -> Path:
    """The card beside a dataset file: ``x.npz`` -> ``x.json``."""
    return Path(path).with_suffix(".json")


def build_card(ds: EpisodeDataset) -> dict[str, Any]:
    """The card of a dataset: provenance from ``ds.meta`` plus figures computed from the arrays."""
    from rbsl_lab import __version__

    spec = ds.spec
    card: dict[str, Any] = {
        "format": FORMAT,
        "task": spec.name,
        "env_id": spec.env_id,
        "episodes": ds.n_episodes,
        "horizon": ds.horizon,
        "obs_dim": int(ds.o.shape[2]),
        "cost_box": ds.cost_box,
        "expert_episodes": int((ds.source == 0).sum()),
        "random_episodes": int((ds.source == 1).sum()),
    }
    card.update(dict(ds.meta))
    card.update({k: round(v, 6) for k, v in ds.statistics().items()})
    card["sha256"] = content_sha256(ds.arrays())
    card["package_version"] = __version__
    return card


def write_npz(arrays: Mapping[str, NDArray[Any]], path: Path | BinaryIO) -> None:
    """Write an ``.npz`` (to a path or an open binary file) whose bytes depend only on the arrays.

    Fixed timestamps, sorted keys.
    """
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=6) as zf:
        for key in sorted(arrays):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arrays[key]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue(), compresslevel=6)


def save(ds: EpisodeDataset, path: str | os.PathLike[str], *, force: bool = False) -> dict[str, Any]:
    """Write ``ds`` to ``path`` (``.npz``) and its card beside it, atomically.

    Args:
        ds: The dataset (it is validated first).
        path: Target ``.npz`` path.
        force: Overwrite existing files; otherwise an existing dataset or card is an error.

    Returns:
        The card written.

    Raises:
        DatasetError: if a file exists and ``force`` is false, or the dataset is inconsistent.
    """
    path = Path(path)
    check_writable(path, force)
    validate(ds, name=str(path))
    card = build_card(ds)
    write_pair(ds.arrays(), card, path, force=force)
    return card


def check_writable(path: Path, force: bool) -> None:
    """Refuse a dataset path that is not ``.npz``, whose files exist unless ``force``, or that cannot be written.

    Raises:
        DatasetError: naming the path.
    """
    if path.suffix != ".npz":
        raise DatasetError(f"{path}: a dataset file must end in .npz")
    for p in (path, card_path(path)):
        if p.is_symlink() and not p.exists():
            raise DatasetError(f"{p}: a broken symbolic link")
        if p.is_dir():
            raise DatasetError(f"{p}: is a directory")
        if p.exists() and not force:
            raise DatasetError(f"{p}: already exists (use --force to overwrite)")
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise DatasetError(f"{folder}: is a file, so {path} cannot be written below it")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise DatasetError(f"{folder}: not writable, so {path} cannot be written")


def _fsync_write(path: Path, write: Any) -> None:
    with path.open("wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())


@contextlib.contextmanager
def _folder_lock(folder: Path) -> Iterator[None]:
    """An exclusive ``flock`` on ``folder`` itself: one dataset pair written there at a time.

    The kernel drops it if the holder dies, so it never goes stale; no lock file is left.
    """
    try:
        import fcntl
    except ImportError:  # no flock (Windows)
        yield
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def pending_cards(path: Path) -> list[tuple[Path, int]]:
    """Cards a writer left beside ``path`` before renaming them into place: ``(file, writer pid)``."""
    card = card_path(path)
    out = []
    for p in path.parent.glob(f".{card.name}.*.pending"):
        with contextlib.suppress(ValueError):
            out.append((p, int(p.name[len(card.name) + 2 : -len(".pending")])))
    return out


def _writer_alive(pid: int) -> bool:
    from rbsl_lab.run_state import process_start_time

    return pid != os.getpid() and process_start_time(pid) is not None


def write_pair(arrays: Mapping[str, NDArray[Any]], card: dict[str, Any], path: Path, force: bool = True) -> None:
    """Write the ``.npz`` and its card beside it so that no reader takes new arrays for old ones.

    Both files are written in full (and fsynced) under temporary names first, then the
    ``.npz`` is renamed into place and **the card last**. Every load checks the arrays against
    the card's checksum, so a reader never accepts new arrays with an old card; and if a kill
    comes between the two renames, the new card is left as ``.NAME.json.<pid>.pending``, which
    :func:`load` renames into place once it has checked that it describes the arrays (nothing is
    lost). Writers in one folder take turns (an exclusive ``flock`` on the folder).

    Args:
        arrays: The arrays by key.
        card: The card (its ``sha256`` must be the arrays').
        path: Target ``.npz``.
        force: Overwrite existing files; otherwise files that appeared since the caller's
            :func:`check_writable` are refused.

    Raises:
        DatasetError: ``force`` is false and another process wrote the files meanwhile.
    """
    card_file = card_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pid = os.getpid()
    tmp_npz = path.with_name(f".{path.name}.{pid}.tmp")
    tmp_card = card_file.with_name(f".{card_file.name}.{pid}.pending")
    with _folder_lock(path.parent):
        if not force:
            for p in (path, card_file):
                if p.exists():
                    raise DatasetError(f"{p}: written meanwhile by another process (use --force to overwrite)")
        _clear_dead_writes(path)
        try:
            _fsync_write(tmp_npz, lambda f: write_npz(arrays, f))
            _fsync_write(tmp_card, lambda f: f.write((json.dumps(card, indent=2, sort_keys=False) + "\n").encode()))
            os.replace(tmp_npz, path)
            os.replace(tmp_card, card_file)  # last: until here the old card names the old arrays
        finally:
            for tmp in (tmp_npz, tmp_card):
                tmp.unlink(missing_ok=True)


def _clear_dead_writes(path: Path) -> None:
    """Remove the temporary files of writers of ``path`` that were killed (best effort)."""
    for stale in [*path.parent.glob(f".{path.name}.*.tmp"), *(p for p, _ in pending_cards(path))]:
        writer = stale.name.split(".")[-2]
        if writer.isdigit() and not _writer_alive(int(writer)):
            with contextlib.suppress(OSError):
                stale.unlink()


def _roll_forward(path: Path, sha: str) -> dict[str, Any] | None:
    """The card a killed writer left pending for exactly these arrays, renamed into place."""
    for pending, pid in pending_cards(path):
        if _writer_alive(pid):
            raise DatasetError(f"{path}: being written by process {pid}; try again when it has finished")
        try:
            card = json.loads(pending.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            continue
        if isinstance(card, dict) and card.get("sha256") == sha:
            with contextlib.suppress(OSError), _folder_lock(path.parent):  # read-only media: use it unrenamed
                os.replace(pending, card_path(path))
            return card
    return None


def validate(ds: EpisodeDataset, name: str = "dataset") -> None:
    """Check an in-memory dataset; raise :class:`DatasetError` naming ``name`` and the problem.

    Checks: dtypes, shapes (one ``N``, horizon 50, the task's observation size), at least one
    episode, finite values, rewards and costs in {0, 1} and equal to the task's functions on
    the stored positions, sources in {0, 1}, obstacle consistent with the observations.
    """

    def fail(problem: str) -> DatasetError:
        return DatasetError(f"{name}: {problem}")

    spec = ds.spec
    if ds.cost_box not in COST_VARIANTS:
        raise fail(f"unknown cost box {ds.cost_box!r} (valid: {', '.join(COST_VARIANTS)})")
    arrays = ds.arrays()
    for key, a in arrays.items():
        if not isinstance(a, np.ndarray):
            raise fail(f"'{key}' is not an array")
        if a.dtype != _DTYPES[key]:
            raise fail(f"'{key}' has dtype {a.dtype}, expected {_DTYPES[key]}")
    n = ds.u.shape[0] if ds.u.ndim >= 1 else 0
    if n == 0:
        raise fail("holds no episodes")
    t = HORIZON
    expected = {
        "o": (n, t + 1, spec.obs_dim),
        "ag": (n, t + 1, 3),
        "g": (n, t, 3),
        "u": (n, t, 4),
        "r": (n, t),
        "c": (n, t),
        "source": (n,),
        "obstacle": (n, 3),
        "seed": (n,),
    }
    if ds.u.ndim >= 2 and ds.u.shape[1] != t:
        raise fail(f"episodes have horizon {ds.u.shape[1]} (actions 'u' {ds.u.shape}), expected {t}")
    for key, shape in expected.items():
        if arrays[key].shape != shape:
            raise fail(f"'{key}' has shape {arrays[key].shape}, expected {shape}")
    for key in _FLOAT_KEYS:
        if not np.isfinite(arrays[key]).all():
            bad = int((~np.isfinite(arrays[key])).sum())
            raise fail(f"'{key}' holds {bad} non-finite value(s) (NaN or inf)")
    for key in ("r", "c"):
        if not np.isin(arrays[key], (0.0, 1.0)).all():
            raise fail(f"'{key}' holds values other than 0 and 1")
    if not np.isin(ds.source, (0, 1)).all():
        raise fail("'source' holds values other than 0 (expert) and 1 (random)")
    if not np.array_equal(ds.ag, ds.o[:, :, spec.achieved_goal_slice]):
        raise fail("'ag' does not match the achieved goal inside 'o'")
    if not np.array_equal(
        np.broadcast_to(ds.obstacle[:, None, :], ds.o[..., spec.obstacle_slice].shape), ds.o[..., spec.obstacle_slice]
    ):
        raise fail("'obstacle' does not match the obstacle position inside 'o'")
    r, c = label_transitions(spec, ds.ag, ds.g, ds.obstacle, ds.cost_box)
    if not np.array_equal(r, ds.r):
        raise fail(f"'r' disagrees with the task's compute_reward on {int((r != ds.r).sum())} step(s)")
    if not np.array_equal(c, ds.c):
        raise fail(f"'c' disagrees with compute_cost ({ds.cost_box} box) on {int((c != ds.c).sum())} step(s)")


def _read_card(path: Path) -> dict[str, Any]:
    """The card beside ``path``; without one, a pending card its (killed) first writer left."""
    cpath = card_path(path)
    if not cpath.exists():
        dead = [p for p, pid in pending_cards(path) if not _writer_alive(pid)]
        if not dead:
            raise DatasetError(f"{path}: its card {cpath.name} is missing")
        cpath = dead[0]  # load checks it against the arrays, then renames it into place
    try:
        card = json.loads(cpath.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{cpath}: not a readable JSON card ({type(exc).__name__})") from None
    return _check_card(card, cpath)


def _check_card(card: Any, cpath: Path) -> dict[str, Any]:
    """A parsed card, checked for the keys :func:`load` relies on (and their types)."""
    if not isinstance(card, dict):
        raise DatasetError(f"{cpath}: a card must be a JSON object")
    for key in ("format", "task", "horizon", "episodes", "sha256", "cost_box"):
        if key not in card:
            raise DatasetError(f"{cpath}: the card lacks '{key}'")
    if card["format"] != FORMAT:
        raise DatasetError(f"{cpath}: unknown format {card['format']!r}, expected {FORMAT!r}")
    for key, kind in (("task", str), ("sha256", str), ("cost_box", str), ("episodes", int), ("horizon", int)):
        if not isinstance(card[key], kind) or isinstance(card[key], bool):
            what = "a whole number" if kind is int else "a string"
            raise DatasetError(f"{cpath}: the card's '{key}' is {card[key]!r}, not {what}")
    return card


#: The most episodes a dataset file may claim (the cap of ``rbsl-lab datasets make``, with room for mixtures).
MAX_EPISODES = 10_000_000


def _check_headers(archive: Any, path: Path, obs_dim: int) -> None:
    """Check every array's ``.npy`` header before its data are read (no allocation of a claimed size).

    The dtype must be the key's, the shape the layout's with one ``N`` for all keys, and the
    bytes the header claims must be there (in the zip member's uncompressed size), so a header
    that claims a 3.5 TiB array is refused instead of allocated.

    Raises:
        DatasetError: naming the file, the key and the problem.
    """
    t = HORIZON
    layout = {
        "o": (t + 1, obs_dim), "ag": (t + 1, 3), "g": (t, 3), "u": (t, 4), "r": (t,), "c": (t,),
        "source": (), "obstacle": (3,), "seed": (),
    }  # fmt: skip
    headers: dict[str, tuple[tuple[int, ...], np.dtype[Any], int, int]] = {}
    for key in KEYS:
        member = f"{key}.npy"
        try:
            info = archive.zip.getinfo(member)
            with archive.zip.open(member) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, _fortran, dtype = np.lib.format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, _fortran, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise ValueError(f"unknown .npy version {version}")
                headers[key] = (tuple(int(x) for x in shape), dtype, f.tell(), info.file_size)
        except (KeyError, ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise DatasetError(f"{path}: '{key}' has no readable .npy header ({exc})") from None
    for key, (_shape, dtype, _, _) in headers.items():  # in validate()'s order: dtypes, horizon, shapes
        if dtype.hasobject:
            raise DatasetError(f"{path}: '{key}' is an object array (pickled data is refused)")
        if dtype != _DTYPES[key]:
            raise DatasetError(f"{path}: '{key}' has dtype {dtype}, expected {_DTYPES[key]}")
    u_shape = headers["u"][0]
    if len(u_shape) >= 2 and u_shape[1] != t:
        raise DatasetError(f"{path}: episodes have horizon {u_shape[1]} (actions 'u' {u_shape}), expected {t}")
    n = u_shape[0] if u_shape else 0
    for key, (shape, dtype, header_len, member_size) in headers.items():
        if shape and shape[0] > MAX_EPISODES:
            raise DatasetError(f"{path}: '{key}' claims {shape[0]:,} episodes (at most {MAX_EPISODES:,})")
        if shape != (n, *layout[key]):
            raise DatasetError(f"{path}: '{key}' has shape {shape}, expected {(n, *layout[key])}")
        nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
        if header_len + nbytes != member_size:
            raise DatasetError(
                f"{path}: '{key}' claims {nbytes:,} bytes of data, its archive member holds "
                f"{max(member_size - header_len, 0):,} (truncated or tampered)"
            )


def _read_arrays(path: Path, obs_dim: int) -> dict[str, NDArray[Any]]:
    try:
        is_zip = zipfile.is_zipfile(path)
    except OSError as exc:
        raise DatasetError(f"{path}: cannot be read ({exc.strerror})") from None
    if not is_zip:  # np.load would take any other bytes for a pickle (and refuse it as one)
        raise DatasetError(f"{path}: not a readable .npz archive (not a zip file: truncated or corrupt)")
    try:
        archive = np.load(path, allow_pickle=False)
    except IsADirectoryError:
        raise DatasetError(f"{path}: is a directory, not a dataset file") from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, zlib.error) as exc:
        raise DatasetError(f"{path}: not a readable .npz archive (truncated or corrupt: {exc})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise DatasetError(f"{path}: holds a single array, not an .npz archive of named arrays")
    with archive:
        keys = set(archive.files)
        missing = [k for k in KEYS if k not in keys]
        if missing:
            raise DatasetError(f"{path}: missing key(s) {', '.join(repr(k) for k in missing)}")
        extra = sorted(keys - set(KEYS))
        if extra:
            raise DatasetError(f"{path}: unexpected key(s) {', '.join(repr(k) for k in extra)}")
        _check_headers(archive, path, obs_dim)
        out: dict[str, NDArray[Any]] = {}
        for k in KEYS:
            try:
                out[k] = archive[k]
            except ValueError as exc:
                if "pickle" in str(exc).lower():
                    raise DatasetError(f"{path}: '{k}' is an object array (pickled data is refused)") from None
                raise DatasetError(f"{path}: '{k}' cannot be read ({exc})") from None
            except (zipfile.BadZipFile, EOFError, OSError, zlib.error) as exc:
                raise DatasetError(
                    f"{path}: '{k}' cannot be read, the archive is truncated or corrupt ({exc})"
                ) from None
        return out


def load(path: str | os.PathLike[str]) -> EpisodeDataset:
    """Load and validate a dataset written by :func:`save`.

    Args:
        path: The ``.npz`` file (its card ``.json`` must lie beside it).

    Returns:
        The dataset, with the card's provenance in ``meta``.

    Raises:
        DatasetError: one line naming the file and the problem: missing file or card, not an
            archive, missing or unexpected key, object array, wrong dtype or shape or horizon,
            NaN, values outside {0, 1}, rewards or costs inconsistent with the task, or a
            checksum that does not match the card.
    """
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"{path}: no such file" + (" (a broken symbolic link)" if path.is_symlink() else ""))
    if path.is_dir():
        raise DatasetError(f"{path}: is a directory, not a dataset file")
    card = _read_card(path)
    try:
        spec = get_task(str(card["task"]))
    except RbslError as exc:
        raise DatasetError(f"{card_path(path)}: {exc}") from None
    if card["horizon"] != HORIZON:
        raise DatasetError(f"{path}: the card's horizon is {card['horizon']}, rbsl_lab's tasks have {HORIZON}")
    arrays = _read_arrays(path, spec.obs_dim)
    sha = content_sha256(arrays)
    if sha != card["sha256"] or not card_path(path).exists():
        pending = _roll_forward(path, sha)  # a write killed between its two renames: finish it
        if pending is None:
            raise DatasetError(f"{path}: checksum mismatch: the arrays are not the ones its card describes")
        card = _check_card(pending, card_path(path))
        if get_task(str(card["task"])).name != spec.name:
            raise DatasetError(f"{card_path(path)}: the card's task changed")
    else:
        _clear_dead_writes(path)  # the pair checks out: what a killed writer left never landed
    if card["cost_box"] not in COST_VARIANTS:
        raise DatasetError(f"{card_path(path)}: unknown cost box {card['cost_box']!r}")
    meta = {k: v for k, v in card.items() if k not in _DERIVED_CARD_KEYS}
    ds = EpisodeDataset(task=spec.name, cost_box=str(card["cost_box"]), meta=meta, **arrays)
    validate(ds, name=str(path))
    if ds.n_episodes != card["episodes"]:
        raise DatasetError(f"{path}: holds {ds.n_episodes} episodes, its card says {card['episodes']}")
    return ds


#: Card keys computed from the arrays (not carried over as provenance).
_DERIVED_CARD_KEYS = frozenset(
    {
        "format",
        "task",
        "env_id",
        "episodes",
        "horizon",
        "obs_dim",
        "cost_box",
        "expert_episodes",
        "random_episodes",
        "sha256",
        "package_version",
        "success_rate",
        "mean_cost_return",
        "violation_share",
        "violation_free_success_share",
        "mean_discounted_return",
    }
)
