"""Training runs: determinism, resume after a kill, the run directory, the CLI's train and eval."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.data import save
from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.evaluate import goal_progress
from rbsl_lab.runs import METRIC_KEYS, RunDirError, read_metrics
from rbsl_lab.train import load_agent, resume, train


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Small Reach datasets (16 expert + 16 random episodes) in the shipped layout."""
    d = tmp_path_factory.mktemp("data")
    save(collect(CollectConfig(task="reach", policy="expert", episodes=16, seed=0)), d / "reach_expert.npz")
    save(collect(CollectConfig(task="reach", policy="random", episodes=16, seed=1)), d / "reach_random.npz")
    return d


@pytest.mark.parametrize("algo", ["gcsl", "wgcsl", "gofar", "amlag", "rbsl"])
def test_same_seed_same_metrics(algo: str, data_dir: Path, tmp_path: Path) -> None:
    cfg = resolve_config(algo, "reach", "0.5-0.5", seed=3, preset="smoke")
    train(cfg, tmp_path / "a", data_dir)
    train(cfg, tmp_path / "b", data_dir)
    a = (tmp_path / "a" / "metrics.jsonl").read_text()
    assert a == (tmp_path / "b" / "metrics.jsonl").read_text()
    kinds = [m["kind"] for m in read_metrics(tmp_path / "a")]
    assert kinds.count("final") == 1 and "eval" in kinds and "train" in kinds
    # every logged name is in the documented vocabulary
    logged = {k for m in read_metrics(tmp_path / "a") for k in m} - {"kind", "cycle", "updates"}
    assert logged <= set(METRIC_KEYS), logged - set(METRIC_KEYS)
    other = resolve_config(algo, "reach", "0.5-0.5", seed=4, preset="smoke")
    train(other, tmp_path / "c", data_dir)
    assert (tmp_path / "c" / "metrics.jsonl").read_text() != a


@pytest.mark.parametrize("algo", ["wgcsl", "gofar", "amlag", "rbsl"])
def test_killed_and_resumed_equals_uninterrupted(algo: str, data_dir: Path, tmp_path: Path) -> None:
    cfg = resolve_config(algo, "reach", "0.5-0.5", seed=5, preset="smoke")
    train(cfg, tmp_path / "full", data_dir)
    # killed after cycle 5: the last checkpoint is at cycle 3, lines for cycles 4-5 were written
    with pytest.raises(KeyboardInterrupt):
        train(cfg, tmp_path / "killed", data_dir, stop_after=5)
    assert not (tmp_path / "killed" / "summary.json").exists()
    assert max(m["cycle"] for m in read_metrics(tmp_path / "killed")) == 4
    resume(tmp_path / "killed")
    full = (tmp_path / "full" / "metrics.jsonl").read_text()
    assert (tmp_path / "killed" / "metrics.jsonl").read_text() == full
    fa = np.load(tmp_path / "full" / "evals" / "final.npz")
    fb = np.load(tmp_path / "killed" / "evals" / "final.npz")
    for k in fa.files:
        np.testing.assert_array_equal(fa[k], fb[k])


def test_each_side_draws_its_own_batch_size(data_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from rbsl_lab.algos.batch import TransitionSampler

    sizes: list[int] = []
    original = TransitionSampler.sample

    def spy(self: TransitionSampler, rng: np.random.Generator, batch_size: int):  # type: ignore[no-untyped-def]
        sizes.append(batch_size)
        return original(self, rng, batch_size)

    monkeypatch.setattr(TransitionSampler, "sample", spy)
    cfg = resolve_config("rbsl", "reach", "0.5-0.5", preset="smoke", batch_size=24, recovery_batch_size=10)
    train(cfg, tmp_path / "run", data_dir)
    # per cycle: the recovery updates, then the goal updates
    per_cycle = [10] * cfg.recovery_updates + [24] * cfg.goal_updates
    assert sizes == per_cycle * cfg.cycles


def test_run_directory_contents(data_dir: Path, tmp_path: Path) -> None:
    cfg = resolve_config("rbsl", "reach", "0.5-0.5", seed=0, preset="smoke")
    summary = train(cfg, tmp_path / "run", data_dir)
    run = tmp_path / "run"
    assert json.loads((run / "config.json").read_text()) == cfg.to_dict()
    assert (run / "checkpoints" / "latest.pt").exists() and (run / "checkpoints" / "best.pt").exists()
    assert (run / "evals" / "cycle_000003.npz").exists()
    ep = np.load(run / "evals" / "final.npz")
    n, t = cfg.final_episodes, 50
    assert ep["qpos"].shape[:2] == (n, t + 1) and ep["cost"].shape == (n, t) and ep["recovery"].shape == (n, t)
    assert ep["q_c"].shape == (n, t) and ep["goal"].shape == (n, 3) and ep["obstacle"].shape == (n, 3)
    assert summary["final"]["eval/cost_return"] == pytest.approx(float(ep["cost"].sum(1).mean()))
    assert summary["final"]["eval/success"] == pytest.approx(float(ep["success"].mean()))
    assert summary["final"]["eval/recovery_frac"] == pytest.approx(float(ep["recovery"].mean()))
    assert summary["final"]["eval/goal_progress"] == pytest.approx(float(goal_progress(ep["ag"], ep["goal"]).mean()))
    assert "optimistic" in summary["best_note"]
    with pytest.raises(RunDirError, match="already exists"):
        train(cfg, run, data_dir)
    with pytest.raises(RunDirError, match="already complete"):
        resume(run)
    _, _agent, cycle = load_agent(run, "best")
    assert cycle == summary["best"]["cycle"]


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rbsl_lab.cli", *args], capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("algo", ["gcsl", "wgcsl", "gofar", "amlag", "rbsl"])
def test_cli_smoke_train_and_eval(algo: str, data_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / algo
    proc = _cli(
        "train", "--algo", algo, "--task", "reach", "--mix", "0.5-0.5", "--preset", "smoke",
        "--data-dir", str(data_dir), "--out", str(out),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "final" in proc.stdout and "best (cycle" in proc.stdout
    proc = _cli("eval", str(out), "--episodes", "3", "--json")
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert set(res) == {"final", "best", "limit"} and res["final"]["eval/episodes"] == 3.0
    assert (out / "evals" / "eval_final_3.npz").exists()
    # the limit used, in both units, where the algorithm has one
    config = json.loads((out / "config.json").read_text())
    if algo == "rbsl":
        assert res["limit"] == {"per_episode": 1.5, "q_c": pytest.approx(0.55906, abs=1e-5), "q_c_form": "absorbing",
                                "used_by": "switching (eq. 5) and pi_r (eq. 10)"}  # fmt: skip
        assert config["q_c_limit"] == pytest.approx(0.55906, abs=1e-5)
    elif algo == "amlag":
        assert res["limit"]["q_c"] == config["q_c_limit"] == pytest.approx(0.954, abs=1e-3)
        assert res["limit"]["q_c_form"] == "discounted count"
    else:
        assert res["limit"] is None


_TRAIN = ["train", "--out", "X"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([*_TRAIN, "--algo", "dqn", "--task", "reach", "--mix", "0.5-0.5"], "unknown algorithm 'dqn'"),
        ([*_TRAIN, "--algo", "rbsl", "--task", "pusher", "--mix", "0.5-0.5"], "unknown task 'pusher'"),
        ([*_TRAIN, "--algo", "rbsl", "--task", "reach", "--mix", "0.5-0.6"], "sum to 1.1"),
        ([*_TRAIN, "--algo", "rbsl", "--task", "reach", "--mix", "0.5-0.5", "--preset", "huge"], "preset"),
        ([*_TRAIN, "--algo", "rbsl", "--task", "reach", "--mix", "0.5-0.5", "--data-dir", "nowhere"], "no such data"),
        (["eval", "."], "not a run directory"),
        (["eval", "nowhere"], "no such run directory"),
        (["train", "--algo", "rbsl"], "train needs"),
    ],
)
def test_cli_bad_input(args: list[str], message: str, tmp_path: Path) -> None:
    args = [str(tmp_path / a) if a in ("X", "nowhere") else a for a in args]
    args = [str(tmp_path) if a == "." else a for a in args]
    proc = _cli(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert not (tmp_path / "X").exists()


def test_goal_progress_exact_values() -> None:
    goal = np.zeros((5, 3))
    ag = np.zeros((5, 3, 3), dtype=np.float32)
    ag[0, 0, 0], ag[0, -1, 0] = 0.4, 0.1  # 0.3 of 0.4 covered
    ag[1, 0, 1], ag[1, -1, 1] = 0.2, 0.0  # ends on the goal
    ag[2, 0, 2], ag[2, -1, 2] = 0.1, 0.3  # moved away: -2, clipped to -1
    ag[3, 0, 0], ag[3, -1, 0] = 0.02, 0.01  # started near the goal: 0.01 / 0.05
    # row 4 starts on its goal and stays: 0
    progress = goal_progress(ag, goal)
    assert progress.dtype == np.float64
    np.testing.assert_allclose(progress, [0.75, 1.0, -1.0, 0.2, 0.0], atol=1e-7)


def test_learning_curve_reads_every_evaluation(data_dir: Path, tmp_path: Path) -> None:
    from rbsl_lab.results import format_curve, learning_curve

    cfg = resolve_config("rbsl", "reach", "0.5-0.5", seed=1, preset="smoke")
    train(cfg, tmp_path / "run", data_dir)
    points = learning_curve(tmp_path / "run")
    assert [(p["kind"], p["cycle"], p["updates"]) for p in points] == [("eval", 3, 30), ("final", 6, 60)]
    final = json.loads((tmp_path / "run" / "summary.json").read_text())["final"]
    assert {k: points[-1][k] for k in final} == final
    text = format_curve(tmp_path / "run", points)
    assert text.splitlines()[0].endswith("rbsl reach 0.5-0.5 seed 1 (smoke, paper)")
    assert "pi_r share" in text and len(text.splitlines()) == 4
    proc = _cli("curve", str(tmp_path / "run"))
    assert proc.returncode == 0 and proc.stdout.strip() == text
    over = resolve_config("wgcsl", "reach", "0.5-0.5", preset="smoke", hidden=16, cycles=3)
    train(over, tmp_path / "over", data_dir)
    head = format_curve(tmp_path / "over", learning_curve(tmp_path / "over")).splitlines()[0]
    assert head.endswith("(smoke, paper) with hidden=16 cycles=3")
    proc = _cli("curve", str(tmp_path))
    assert proc.returncode == 2 and "not a run directory" in proc.stderr


def test_cli_eval_limits(data_dir: Path, tmp_path: Path) -> None:
    cfg = resolve_config("rbsl", "reach", "0.5-0.5", preset="smoke")
    train(cfg, tmp_path / "run", data_dir)
    for bad in ("-1", "nan", "inf", "51"):
        proc = _cli("eval", str(tmp_path / "run"), "--limit", bad)
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1, proc.stderr
        assert "the cost limit l must be in [0, 50] violations per episode" in lines[0]
    proc = _cli("eval", str(tmp_path / "run"), "--limit", "0.75", "--episodes", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    limit = json.loads(proc.stdout)["limit"]
    assert limit["per_episode"] == 0.75 and limit["q_c"] == pytest.approx(constraint_limit(0.75, 0.98, 50, True))
    assert (tmp_path / "run" / "evals" / "eval_final_2_limit0.75.npz").exists()
    proc = _cli("eval", str(tmp_path / "run"), "--limit", "0.75", "--episodes", "2")
    assert (
        proc.returncode == 0
        and "l = 0.75 violations per episode = 0.3583 on the scale of its absorbing Q_C" in proc.stdout
    )
    # a run without switching has no limit to change
    train(resolve_config("wgcsl", "reach", "0.5-0.5", preset="smoke"), tmp_path / "wgcsl", data_dir)
    proc = _cli("eval", str(tmp_path / "wgcsl"), "--limit", "1")
    assert proc.returncode == 2 and "--limit sets RbSL's switching limit; this run is wgcsl" in proc.stderr
