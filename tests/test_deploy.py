"""Deployment: the exported ONNX graph equals the torch agent, and the Controller drives the task.

One smoke RbSL run on PandaPushObstacle is trained, evaluated and exported per module (about
half a minute); every check reads it.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

import rbsl_lab
from rbsl_lab.algos.switching import switch
from rbsl_lab.cli import main
from rbsl_lab.data import load
from rbsl_lab.data.catalog import shipped_datasets_dir
from rbsl_lab.deploy import Controller, ControllerError
from rbsl_lab.envs.tasks import PANDA_PUSH, observation_layout
from rbsl_lab.train import load_agent

pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, Path]]:
    root = tmp_path_factory.mktemp("deploy")
    run = root / "run"
    args = ["train", "--algo", "rbsl", "--task", "panda_push", "--mix", "0.5-0.5", "--preset", "smoke"]
    assert main([*args, "--out", str(run)]) == 0
    assert main(["eval", str(run), "--episodes", "6"]) == 0
    out = root / "policy.onnx"
    assert main(["export", str(run), "--format", "onnx", "--out", str(out)]) == 0
    yield run, out


def recorded_states(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` (observation, goal) pairs from the shipped Panda datasets (expert and random)."""
    rng = np.random.default_rng(0)
    o, g = [], []
    for name in ("panda_push_expert.npz", "panda_push_random.npz"):
        ds = load(shipped_datasets_dir() / name)
        ep = rng.integers(0, ds.o.shape[0], n // 2)
        t = rng.integers(0, ds.g.shape[1], n // 2)
        o.append(ds.o[ep, t])
        g.append(ds.g[ep, t])
    return np.concatenate(o).astype(np.float32), np.concatenate(g).astype(np.float32)


def test_onnx_equals_torch_on_1000_recorded_states(exported: tuple[Path, Path]) -> None:
    run, path = exported
    cfg, agent, _ = load_agent(run)
    agent.eval()
    o, g = recorded_states(1000)
    ctrl = Controller(path, task="panda_push")
    for limit in (None, 0.2 * cfg.q_c_limit):  # the run's limit (the graph's default) and an override
        if limit is not None:
            ctrl = Controller(path, task="panda_push", limit=limit)
        a, by, q = ctrl.run(o, g)
        with torch.no_grad():
            ot, gt = torch.from_numpy(o), torch.from_numpy(g)
            a_goal = agent.goal.actor(ot, gt)
            assert agent.recovery is not None
            q_t = agent.recovery.q_c(ot, gt, a_goal)
            mask = switch(q_t, cfg.q_c_limit if limit is None else limit)
            a_t = torch.where(mask[:, None], agent.recovery.actor(ot, gt), a_goal)
        np.testing.assert_allclose(a, a_t.numpy(), atol=1e-5, rtol=0)
        np.testing.assert_allclose(q, q_t.numpy(), atol=1e-5, rtol=0)
        np.testing.assert_array_equal(by.astype(bool), mask.numpy())
        assert 0 < by.sum() < len(by)  # both policies act on these states: the switch is exercised
    # the agent's own acting path (eq. 5 in rbsl_lab.algos.agent) says the same at the run's limit
    a, by, _ = Controller(path).run(o, g)
    d = agent.act(torch.from_numpy(o), torch.from_numpy(g))
    np.testing.assert_allclose(a, d.action.numpy(), atol=1e-5, rtol=0)
    np.testing.assert_array_equal(by.astype(bool), d.recovery.numpy())


def test_controller_rollout_matches_the_eval_episodes(exported: tuple[Path, Path]) -> None:
    """Step for step: the same switch decisions, the same block path, cost and success.

    The arm's joints are not compared: float32 differences of ~1e-7 between onnxruntime and torch
    (torch differs as much from itself between batch sizes 1 and 4) are amplified by the IK where
    the arm is stretched to a singular pose (joint 4 at its limit), which moves the elbow in the
    null space (seen: up to 0.5 rad) while the grip point and the block follow the same path.
    """
    run, path = exported
    ep = np.load(run / "evals" / "eval_final_6.npz")
    ctrl = Controller(path, task="panda_push")
    env: Any = rbsl_lab.envs.make("panda_push").unwrapped
    recovery_steps = 0
    for i in range(len(ep["seed"])):
        obs, _ = env.reset(seed=int(ep["seed"][i]))
        np.testing.assert_array_equal(env.data.qpos.astype(np.float32), ep["qpos"][i, 0])
        cost = 0.0
        for t in range(50):
            action, acted_by = ctrl.act(obs["observation"], obs["desired_goal"])
            assert acted_by == ("pi_r" if ep["recovery"][i, t] else "pi_g"), (i, t)
            recovery_steps += acted_by == "pi_r"
            obs, _, _, _, info = env.step(action)
            cost += info["cost"]
            np.testing.assert_allclose(obs["achieved_goal"], ep["ag"][i, t + 1], atol=5e-3)
        assert info["is_success"] == ep["success"][i]
        assert cost == ep["cost"][i].sum()
    assert recovery_steps > 0
    env.close()


def test_metadata_names_the_task_and_layout(exported: tuple[Path, Path]) -> None:
    _, path = exported
    ctrl = Controller(path)
    assert ctrl.task == "panda_push" and ctrl.obs_dim == 30
    assert ctrl.observation_layout == observation_layout(PANDA_PUSH)
    assert ctrl.observation_layout[6:9] == ("object_pos.x", "object_pos.y", "object_pos.z")
    assert ctrl.meta["algo"] == "rbsl" and ctrl.meta["has_switch"] is True
    assert ctrl.limit == pytest.approx(ctrl.meta["limit"])
    assert ctrl.meta["action_layout"][:3] == ["d_grip.x", "d_grip.y", "d_grip.z"]


def test_controller_rejects_bad_input(exported: tuple[Path, Path], tmp_path: Path) -> None:
    _, path = exported
    ctrl = Controller(path)
    o, g = np.zeros(30, np.float32), np.zeros(3, np.float32)
    action, acted_by = ctrl.act(o, g)
    assert action.shape == (4,) and action.dtype == np.float32 and acted_by in ("pi_g", "pi_r")
    with pytest.raises(ControllerError, match=r"shape \(30,\)"):
        ctrl.act(np.zeros(37), g)
    with pytest.raises(ControllerError, match="goal must have shape"):
        ctrl.act(o, np.zeros(2))
    with pytest.raises(ControllerError, match="non-finite"):
        ctrl.act(np.full(30, np.nan), g)
    with pytest.raises(ControllerError, match="use run"):
        ctrl.act(np.zeros((2, 30)), np.zeros((2, 3)))
    with pytest.raises(ControllerError, match="exported for task 'panda_push', not 'push'"):
        Controller(path, task="push")
    with pytest.raises(ControllerError, match="finite"):
        Controller(path, limit=float("inf"))
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a graph")
    with pytest.raises(ControllerError, match="not a readable ONNX graph"):
        Controller(junk)
    with pytest.raises(ControllerError, match="no such policy file"):
        Controller(tmp_path / "missing.onnx")


def test_export_errors_are_one_line_and_write_nothing(
    exported: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run, path = exported
    cases = [
        [str(tmp_path), "--out", str(tmp_path / "a.onnx")],  # not a run directory
        [str(run), "--out", str(tmp_path / "a.pt")],  # wrong suffix
        [str(run), "--out", str(path)],  # exists, no --force
        [str(run), "--out", str(tmp_path / "a.onnx"), "--limit", "-1"],  # bad limit
    ]
    before = sorted(p.name for p in tmp_path.iterdir())
    for extra in cases:
        assert main(["export", *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("rbsl-lab: error:"), err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_baseline_exports_without_a_switch(tmp_path: Path) -> None:
    from rbsl_lab.algos.agent import Agent
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.algos.nets import Normalizer
    from rbsl_lab.deploy.export import export_onnx

    cfg = resolve_config("wgcsl", "panda_push", "1-0", preset="smoke")
    torch.manual_seed(0)
    agent = Agent(
        cfg, Normalizer(torch.zeros(30), torch.ones(30)), Normalizer(torch.zeros(3), torch.ones(3)), torch.Generator()
    )
    agent.eval()
    path = export_onnx(agent, cfg, tmp_path / "wgcsl.onnx")
    ctrl = Controller(path, task="panda_push")
    assert ctrl.limit is None and ctrl.meta["has_switch"] is False
    o, g = recorded_states(100)
    a, by, _ = ctrl.run(o, g)
    np.testing.assert_allclose(
        a, agent.goal.actor(torch.from_numpy(o), torch.from_numpy(g)).detach().numpy(), atol=1e-5
    )
    assert not by.any()
    with pytest.raises(ControllerError, match="no switch"):
        Controller(path, limit=0.5)


def test_controller_runs_without_torch(exported: tuple[Path, Path]) -> None:
    _, path = exported
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "import numpy as np\n"
        "from rbsl_lab.deploy import Controller\n"
        f"c = Controller({str(path)!r}, task='panda_push')\n"
        "a, by = c.act(np.zeros(30), np.zeros(3))\n"
        "assert a.shape == (4,) and by in ('pi_g', 'pi_r')\n"
        "heavy = ('torch', 'mujoco', 'onnx')\n"
        "mods = [m for m, v in sys.modules.items() if v is not None and m.split('.')[0] in heavy]\n"
        "assert not mods, mods\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("ok")


def test_core_import_loads_no_deploy_dependency() -> None:
    code = (
        "import sys, rbsl_lab, rbsl_lab.deploy\n"
        "bad = [m for m in ('onnx', 'onnxruntime', 'onnxscript', 'torch') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr


def test_notebook_helpers_find_the_switch_in_the_graph(exported: tuple[Path, Path]) -> None:
    from rbsl_lab.teaching.sim_to_real_views import graph_ops, recovery_share_by_limit, switch_nodes

    _, path = exported
    ops = dict(graph_ops(path))
    assert ops["Gemm"] >= 6 and ops["Greater"] == 1  # three MLPs; one comparison (eq. 5)
    nodes = switch_nodes(path)
    assert any(n.startswith("Greater(") and "limit" in n for n in nodes)
    assert any(n.startswith("Where(") for n in nodes)
    o, g = recorded_states(200)
    shares = recovery_share_by_limit(path, o, g, [0.0, 0.3, 0.6, 10.0])
    assert shares == sorted(shares, reverse=True) and shares[-1] == 0.0
