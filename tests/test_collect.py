"""Collection: byte-identical output for any worker count, seeds, provenance, the datasets CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rbsl_lab.data import load, save
from rbsl_lab.data.collect import CollectConfig, collect, episode_seeds, make_command
from rbsl_lab.errors import RbslError


def test_same_bytes_whatever_the_worker_count(tmp_path: Path) -> None:
    cfg = CollectConfig(task="slide", policy="random", episodes=7, seed=11)
    save(collect(cfg, workers=1), tmp_path / "one.npz")
    save(collect(cfg, workers=2), tmp_path / "two.npz")
    assert (tmp_path / "one.npz").read_bytes() == (tmp_path / "two.npz").read_bytes()
    assert (tmp_path / "one.json").read_text().replace("one.npz", "X") == (tmp_path / "two.json").read_text().replace(
        "two.npz", "X"
    )


def test_episode_depends_only_on_seed_and_index() -> None:
    cfg = CollectConfig(task="reach", policy="random", episodes=5, seed=2)
    full = collect(cfg)
    tail = collect(CollectConfig(task="reach", policy="random", episodes=3, seed=2))
    np.testing.assert_array_equal(full.u[:3], tail.u)
    assert episode_seeds(2, 0)[0] == int(full.seed[0])
    other = collect(CollectConfig(task="reach", policy="random", episodes=5, seed=3))
    assert not np.array_equal(other.o[:, 0], full.o[:, 0])  # different scenes


def test_card_records_provenance(tmp_path: Path) -> None:
    cfg = CollectConfig(task="push", policy="random", episodes=3, seed=4)
    ds = collect(cfg, command=make_command(cfg, "out.npz"))
    card = save(ds, tmp_path / "out.npz")
    assert card["command"] == "rbsl-lab datasets make --task push --policy random --episodes 3 --seed 4 --out out.npz"
    assert card["random_episodes"] == 3 and card["expert_episodes"] == 0
    assert load(tmp_path / "out.npz").meta["seed"] == 4


@pytest.mark.parametrize(
    "kw",
    [
        {"policy": "greedy"},
        {"episodes": 0},
        {"seed": -1},
        {"noise": 2.0},
        {"clearance": (0.05, 0.01)},
        {"cost_box": "huge"},
        {"task": "pusher"},
    ],
)
def test_bad_collect_config(kw: dict[str, object]) -> None:
    base: dict[str, object] = {"task": "push", "policy": "random", "episodes": 2}
    with pytest.raises(RbslError):
        CollectConfig(**{**base, **kw}).check()  # type: ignore[arg-type]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


def test_cli_make_list_info_and_refuse_overwrite(tmp_path: Path) -> None:
    make = ["datasets", "make", "--task", "reach", "--policy", "random", "--episodes", "4", "--out", "r.npz"]
    proc = _cli(*make, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "wrote r.npz (4 episodes)" in proc.stdout
    before = (tmp_path / "r.npz").read_bytes()
    proc = _cli(*make, "--seed", "9", cwd=tmp_path)
    assert proc.returncode == 2 and "already exists (use --force" in proc.stderr
    assert (tmp_path / "r.npz").read_bytes() == before
    proc = _cli(*make, "--seed", "9", "--force", cwd=tmp_path)
    assert proc.returncode == 0 and (tmp_path / "r.npz").read_bytes() != before
    proc = _cli("datasets", "list", str(tmp_path), cwd=tmp_path)
    assert proc.returncode == 0 and "r.npz" in proc.stdout and "reach" in proc.stdout
    proc = _cli("datasets", "info", "r.npz", cwd=tmp_path)
    assert proc.returncode == 0 and "o=(4, 51, 19)" in proc.stdout and "<- differs" not in proc.stdout
    card = json.loads((tmp_path / "r.json").read_text())
    assert card["seed"] == 9


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--task", "pusher", "--policy", "random", "--episodes", "2"], "unknown task 'pusher'"),
        (["--task", "push", "--policy", "greedy", "--episodes", "2"], "invalid choice: 'greedy'"),
        (["--task", "push", "--policy", "random", "--episodes", "-3"], "expected a whole number from 1"),
        (["--task", "push", "--policy", "expert", "--episodes", "2", "--noise", "5"], "noise must lie in [0, 1]"),
    ],
)
def test_cli_make_bad_flags(args: list[str], message: str, tmp_path: Path) -> None:
    proc = _cli("datasets", "make", *args, "--out", "x.npz", cwd=tmp_path)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr
    assert not (tmp_path / "x.npz").exists()


def test_make_policy_names() -> None:
    from rbsl_lab.data.experts import RandomPolicy, ScriptedExpert, make_policy
    from rbsl_lab.errors import InvalidOptionError

    assert isinstance(make_policy("expert", "push"), ScriptedExpert)
    assert isinstance(make_policy("random", "push"), RandomPolicy)
    with pytest.raises(InvalidOptionError, match="expert, random"):
        make_policy("greedy", "push")
