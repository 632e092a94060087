"""examples/panda_joint_control.py: the joint-position loop runs an exported graph and reports."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "panda_joint_control.py"

pytest.importorskip("onnxruntime")


@pytest.fixture(scope="module")
def graph(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from rbsl_lab.algos.agent import Agent
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.algos.nets import Normalizer
    from rbsl_lab.deploy.export import export_onnx

    cfg = resolve_config("rbsl", "panda_push", "1-0", preset="smoke")
    torch.manual_seed(0)
    agent = Agent(
        cfg, Normalizer(torch.zeros(30), torch.ones(30)), Normalizer(torch.zeros(3), torch.ones(3)), torch.Generator()
    )
    return export_onnx(agent.eval(), cfg, tmp_path_factory.mktemp("ex") / "policy.onnx")


def test_joint_loop_runs_and_reports(graph: Path) -> None:
    out = subprocess.run(
        [sys.executable, str(EXAMPLE), str(graph), "--episodes", "2", "--noise", "0.005"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stderr
    assert "joint position control, camera noise 5.0 mm: success" in out.stdout
    assert "the task's own loop" in out.stdout


def test_observation_is_filled_by_layout_names(graph: Path) -> None:
    sys.path.insert(0, str(EXAMPLE.parent))
    try:
        import panda_joint_control as ex
    finally:
        sys.path.pop(0)
    from rbsl_lab.deploy import Controller

    ctrl = Controller(graph)
    loop = ex.JointLoop(ctrl, ex.Camera(0.0, np.random.default_rng(0)))
    obs, _ = loop.env.reset(seed=3)
    now = loop.observe(None)
    o = loop.observation(now, None)
    # noise-free camera: positions and differences equal the task's own observation
    true = obs["observation"]
    for sl in (slice(0, 3), slice(6, 9), slice(18, 21), slice(24, 30)):
        np.testing.assert_allclose(o[sl], true[sl], atol=1e-6)
    assert not o[9:12].any() and not o[15:18].any()  # rotation, angular velocity: not measured


def test_bad_arguments_are_one_line(tmp_path: Path) -> None:
    out = subprocess.run(
        [sys.executable, str(EXAMPLE), str(tmp_path / "missing.onnx")], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
