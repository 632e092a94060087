"""The on-disk dataset format: round trip, determinism, validation of a corpus of malformed files."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rbsl_lab.data import DatasetError, load, save
from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.data.dataset import EpisodeDataset, card_path, content_sha256


@pytest.fixture(scope="module")
def small_push() -> EpisodeDataset:
    """Six real Push episodes of the random policy (fast, ~0.5 s)."""
    return collect(CollectConfig(task="push", policy="random", episodes=6, seed=3))


@pytest.fixture()
def saved(tmp_path: Path, small_push: EpisodeDataset) -> Path:
    path = tmp_path / "push_random.npz"
    save(small_push, path)
    return path


def test_round_trip(saved: Path, small_push: EpisodeDataset) -> None:
    ds = load(saved)
    for key, value in small_push.arrays().items():
        np.testing.assert_array_equal(getattr(ds, key), value)
        assert getattr(ds, key).dtype == value.dtype
    card = json.loads(card_path(saved).read_text())
    assert card["episodes"] == 6 and card["horizon"] == 50 and card["task"] == "push"
    assert card["policy"] == "random" and card["seed"] == 3
    assert card["sha256"] == content_sha256(small_push.arrays())
    assert ds.meta["policy"] == "random"
    assert "o=(6, 51, 37)" in repr(ds)


def test_same_data_same_bytes(tmp_path: Path, small_push: EpisodeDataset) -> None:
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    save(small_push, a)
    save(small_push, b)
    assert a.read_bytes() == b.read_bytes()


def test_save_refuses_to_overwrite(saved: Path, small_push: EpisodeDataset) -> None:
    before = saved.read_bytes()
    with pytest.raises(DatasetError, match="already exists"):
        save(small_push, saved)
    assert saved.read_bytes() == before
    save(small_push, saved, force=True)


def _write_raw(path: Path, arrays: dict[str, Any], card: dict[str, Any]) -> None:
    with path.open("wb") as f:
        np.savez(f, **arrays)
    card_path(path).write_text(json.dumps(card))


def _arrays_and_card(saved: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    with np.load(saved) as npz:
        arrays = {k: npz[k] for k in npz.files}
    return arrays, json.loads(card_path(saved).read_text())


def _rehash(arrays: dict[str, Any], card: dict[str, Any]) -> None:
    card["sha256"] = content_sha256(arrays)


def _truncated(path: Path, saved: Path) -> None:
    data = saved.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    card_path(path).write_text(card_path(saved).read_text())


def _mutate(fn: Callable[[dict[str, Any], dict[str, Any]], None], rehash: bool = True) -> Callable[[Path, Path], None]:
    def build(path: Path, saved: Path) -> None:
        arrays, card = _arrays_and_card(saved)
        fn(arrays, card)
        if rehash:
            _rehash(arrays, card)
        _write_raw(path, arrays, card)

    return build


def _set(key: str, value: Callable[[Any], Any]) -> Callable[[dict[str, Any], dict[str, Any]], None]:
    def fn(arrays: dict[str, Any], card: dict[str, Any]) -> None:
        arrays[key] = value(arrays[key])

    return fn


def _nan(a: Any) -> Any:
    a = a.copy()
    a[0, 3, 2] = np.nan
    return a


def _drop(key: str) -> Callable[[dict[str, Any], dict[str, Any]], None]:
    def fn(arrays: dict[str, Any], card: dict[str, Any]) -> None:
        del arrays[key]

    return fn


def _horizon_49(arrays: dict[str, Any], card: dict[str, Any]) -> None:
    for k in ("o", "ag"):
        arrays[k] = arrays[k][:, :50]
    for k in ("g", "u", "r", "c"):
        arrays[k] = arrays[k][:, :49]


def _card_horizon(arrays: dict[str, Any], card: dict[str, Any]) -> None:
    card["horizon"] = 49


def _empty(arrays: dict[str, Any], card: dict[str, Any]) -> None:
    for k in list(arrays):
        arrays[k] = arrays[k][:0]
    card["episodes"] = 0


def _object_array(path: Path, saved: Path) -> None:
    arrays, card = _arrays_and_card(saved)
    arrays["u"] = np.array([[object()]] * 6, dtype=object)
    with path.open("wb") as f:
        np.savez(f, **arrays)  # pickles the object array
    card_path(path).write_text(json.dumps(card))


def _changed_data(arrays: dict[str, Any], card: dict[str, Any]) -> None:
    arrays["u"] = arrays["u"] * 0.5


def _bad_cost(arrays: dict[str, Any], card: dict[str, Any]) -> None:
    arrays["c"] = arrays["c"].copy()
    arrays["c"][0, 0] = 0.5


def _flipped_reward(arrays: dict[str, Any], card: dict[str, Any]) -> None:
    arrays["r"] = 1.0 - arrays["r"]


def _not_zip(path: Path, saved: Path) -> None:
    path.write_bytes(b"this is not a zip archive\n" * 10)
    card_path(path).write_text(card_path(saved).read_text())


def _no_card(path: Path, saved: Path) -> None:
    path.write_bytes(saved.read_bytes())


def _bad_json(path: Path, saved: Path) -> None:
    path.write_bytes(saved.read_bytes())
    card_path(path).write_text("{not json")


MALFORMED: dict[str, tuple[Callable[[Path, Path], None], str]] = {
    "truncated": (_truncated, "truncated or corrupt"),
    "nan": (_mutate(_set("o", _nan)), "non-finite"),
    "wrong_dtype": (_mutate(_set("o", lambda a: a.astype(np.float64))), "dtype float64, expected float32"),
    "wrong_shape": (_mutate(_set("o", lambda a: a[:, :, :36])), "shape (6, 51, 36), expected (6, 51, 37)"),
    "missing_key": (_mutate(_drop("c")), "missing key(s) 'c'"),
    "object_array": (_object_array, "object array"),
    "checksum_mismatch": (_mutate(_changed_data, rehash=False), "checksum mismatch"),
    "wrong_horizon": (_mutate(_horizon_49), "horizon 49 (actions"),
    "card_horizon": (_mutate(_card_horizon), "horizon is 49"),
    "empty": (_mutate(_empty), "holds no episodes"),
    "cost_not_binary": (_mutate(_bad_cost), "'c' holds values other than 0 and 1"),
    "reward_inconsistent": (_mutate(_flipped_reward), "'r' disagrees with the task's compute_reward"),
    "not_a_zip": (_not_zip, "not a readable .npz archive"),
    "missing_card": (_no_card, "card bad.json is missing"),
    "card_not_json": (_bad_json, "not a readable JSON card"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_file_rejected(case: str, tmp_path: Path, saved: Path) -> None:
    build, expected = MALFORMED[case]
    bad = tmp_path / "bad.npz"
    build(bad, saved)
    with pytest.raises(DatasetError) as err:
        load(bad)
    message = str(err.value)
    assert message.startswith((str(bad), str(card_path(bad)))), message
    assert expected in message, message
    assert "\n" not in message


@pytest.mark.parametrize("case", ["truncated", "nan", "object_array", "checksum_mismatch", "missing_key"])
def test_cli_rejects_malformed_with_exit_2(case: str, tmp_path: Path, saved: Path) -> None:
    build, expected = MALFORMED[case]
    bad = tmp_path / "bad.npz"
    build(bad, saved)
    before = bad.read_bytes()
    proc = subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", "datasets", "info", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("rbsl-lab: error: ") and expected in lines[0]
    assert "Traceback" not in proc.stderr
    assert bad.read_bytes() == before


def test_load_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="no such file"):
        load(tmp_path / "nope.npz")
