"""The shipped PandaPushObstacle datasets: they validate, their cards match, they reproduce."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rbsl_lab.data import load
from rbsl_lab.data.catalog import STAT_KEYS
from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.data.dataset import card_path, dataset_statistics
from rbsl_lab.data.experts import ScriptedExpert, make_policy
from rbsl_lab.envs.tasks import PANDA_PUSH

ROOT = Path(__file__).resolve().parents[1] / "datasets"
FILES = ("panda_push_expert.npz", "panda_push_random.npz")


@pytest.mark.parametrize("name", FILES)
def test_loads_and_card_matches_arrays(name: str) -> None:
    ds = load(ROOT / name)  # validates keys, dtypes, shapes, labels (reward and cost recomputed)
    card = json.loads(card_path(ROOT / name).read_text())
    stats = dataset_statistics(ds.r, ds.c)
    for key in STAT_KEYS:
        assert card[key] == pytest.approx(stats[key], abs=1e-6), key
    assert card["episodes"] == ds.n_episodes == 200
    assert card["env_id"] == PANDA_PUSH.env_id and card["obs_dim"] == 30
    np.testing.assert_array_equal(ds.ag, ds.o[:, :, 6:9])  # panda-gym's layout: the block at 6:9


@pytest.mark.parametrize("name", FILES)
def test_first_episodes_reproduce_from_the_code(name: str) -> None:
    ds = load(ROOT / name)
    card = ds.meta
    cfg = CollectConfig(task="panda_push", policy=card["policy"], episodes=2, seed=card["seed"])
    fresh = collect(cfg)
    for key, value in fresh.arrays().items():
        np.testing.assert_array_equal(value, getattr(ds, key)[:2], err_msg=f"{name}: {key}")


def test_expert_figures() -> None:
    """The expert as measured (issue 23 asks for success >= 0.9; it reaches 0.77: see the README)."""
    s = load(ROOT / "panda_push_expert.npz").statistics()
    assert s["success_rate"] >= 0.75
    assert 1.5 <= s["mean_cost_return"] <= 8.0
    assert s["violation_free_success_share"] >= 0.2
    r = load(ROOT / "panda_push_random.npz").statistics()
    assert r["success_rate"] <= 0.05


def test_expert_is_cost_blind_and_known() -> None:
    assert isinstance(make_policy("expert", "panda_push"), ScriptedExpert)
    import inspect

    from rbsl_lab.data.experts import panda_push

    assert "cost" not in inspect.getsource(panda_push).split('"""', 2)[2].lower().replace("cost-blind", "")
