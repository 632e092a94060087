"""The shipped tiny datasets: they load and validate, their cards match the arrays and the code."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from rbsl_lab.data import load
from rbsl_lab.data.catalog import STAT_KEYS
from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.data.dataset import card_path, dataset_statistics

ROOT = Path(__file__).resolve().parents[1] / "datasets"
TASKS = ("reach", "push", "pickandplace", "slide")
FILES = [f"{t}_{p}.npz" for t in TASKS for p in ("expert", "random")]
#: The Panda task's pair (200 episodes each; checked in tests/test_panda_datasets.py).
PANDA_FILES = ["panda_push_expert.npz", "panda_push_random.npz"]

#: The issue's targets for the scripted experts (success, cost-return range, safe successes).
TARGET_SUCCESS = {"reach": 0.9, "push": 0.9, "pickandplace": 0.9, "slide": 0.3}


def test_all_shipped_and_small() -> None:
    present = sorted(p.name for p in ROOT.glob("*.npz"))
    assert present == sorted(FILES + PANDA_FILES)
    everything = FILES + PANDA_FILES
    assert sum((ROOT / f).stat().st_size + card_path(ROOT / f).stat().st_size for f in everything) <= 25e6


def test_checksum_file_matches_bytes() -> None:
    sums = dict(line.split()[::-1] for line in (ROOT / "SHA256SUMS").read_text().splitlines())
    for f in FILES + PANDA_FILES:
        assert hashlib.sha256((ROOT / f).read_bytes()).hexdigest() == sums[f], f


@pytest.mark.parametrize("name", FILES)
def test_loads_and_card_matches_arrays(name: str) -> None:
    ds = load(ROOT / name)  # validates keys, dtypes, shapes, labels, checksum
    card = json.loads(card_path(ROOT / name).read_text())
    stats = dataset_statistics(ds.r, ds.c)
    for key in STAT_KEYS:
        assert card[key] == pytest.approx(stats[key], abs=1e-6), key
    assert card["episodes"] == ds.n_episodes == 500
    policy = name.split("_")[1].removesuffix(".npz")
    assert card["policy"] == policy
    assert (ds.source == (0 if policy == "expert" else 1)).all()
    assert card["command"].startswith("rbsl-lab datasets make")


@pytest.mark.parametrize("task", TASKS)
def test_expert_meets_the_targets(task: str) -> None:
    s = load(ROOT / f"{task}_expert.npz").statistics()
    assert s["success_rate"] >= TARGET_SUCCESS[task]
    assert 1.5 <= s["mean_cost_return"] <= 8.0
    assert s["violation_free_success_share"] >= 0.2


@pytest.mark.parametrize("name", FILES)
def test_first_episodes_reproduce_from_the_code(name: str) -> None:
    ds = load(ROOT / name)
    card = ds.meta
    cfg = CollectConfig(
        task=ds.task,
        policy=card["policy"],
        episodes=3,
        seed=card["seed"],
        noise=card.get("noise", 0.1),
        clearance=tuple(card.get("clearance", (0.01, 0.06))),
    )
    fresh = collect(cfg)
    for key, value in fresh.arrays().items():
        np.testing.assert_array_equal(value, getattr(ds, key)[:3], err_msg=f"{name}: {key}")
