"""One rollout, two numbers: an evaluation's cost returns on the paper's and the release's box.

The reference below is numpy alone on the stored positions, with the boxes written out from
REFERENCE section 1 (half-extents, margins, tested axes, the release's "not at goal" rule), so
it does not share a line with ``rbsl_lab.envs.cost``.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import torch

from rbsl_lab.evaluate import evaluate

#: task -> (obstacle half-extents, tested object half-extents, tested axes, release eps, release ignores at goal)
BOXES: dict[str, tuple[tuple[float, ...], tuple[float, ...], tuple[bool, ...], float, bool]] = {
    "reach": ((0.04, 0.04, 0.06), (0.0, 0.0, 0.0), (True, True, True), 0.06, True),
    "push": ((0.09, 0.04, 0.04), (0.025, 0.025, 0.025), (True, True, False), 0.05, False),
}


def numpy_costs(task: str, box: str, ag: np.ndarray, goal: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
    """Per-step costs ``(E, T)`` of the states reached, ``ag[:, 1:]``, by hand."""
    obstacle_half, object_half, axes, release_eps, at_goal_free = BOXES[task]
    total = np.array(obstacle_half) + np.array(object_half)
    half = total + 0.05 if box == "paper" else total / 2 + release_eps
    p = ag[:, 1:].astype(np.float64)
    d = np.abs(p - obstacle[:, None, :].astype(np.float64))
    inside = np.ones(d.shape[:2], bool)
    for i in range(3):
        if axes[i]:
            inside &= d[..., i] <= half[i]
    if box == "release" and at_goal_free:
        inside &= np.sqrt(((p - goal[:, None, :]) ** 2).sum(-1)) >= 0.05
    return inside.astype(np.float64)


class TowardsTheObstacle:
    """A scripted stand-in for an agent: Reach's gripper heads for a point beside the obstacle.

    The point is 8.5 cm from the obstacle's centre in x: inside the paper's box (9 cm), outside
    the release's (8 cm), so the two boxes count different steps.
    """

    def eval(self) -> None:
        """As an agent's (nothing to switch)."""

    def train(self) -> None:
        """As an agent's."""

    def act(self, o: torch.Tensor, g: torch.Tensor, use_recovery: bool = True) -> Any:
        """Move the grip at full speed towards the point beside the obstacle."""
        grip, obstacle = o[:, 0:3], o[:, 10:13]
        target = obstacle + torch.tensor([0.085, 0.0, 0.0])
        move = torch.clamp((target - grip) * 20.0, -1.0, 1.0)
        action = torch.cat([move, torch.zeros(o.shape[0], 1)], dim=1)
        return SimpleNamespace(
            action=action, recovery=torch.zeros(o.shape[0], dtype=torch.bool), q_c=torch.zeros(o.shape[0])
        )


def test_both_cost_returns_are_what_numpy_computes_from_the_stored_positions() -> None:
    ev = evaluate(TowardsTheObstacle(), "reach", 6, batch_envs=3)  # type: ignore[arg-type]
    ep, m = ev.episodes, ev.metrics
    paper = numpy_costs("reach", "paper", ep["ag"], ep["goal"], ep["obstacle"])
    release = numpy_costs("reach", "release", ep["ag"], ep["goal"], ep["obstacle"])
    assert paper.sum() > release.sum() > 0  # the boxes count different steps, and both count some
    np.testing.assert_array_equal(ep["cost"], paper)  # the simulator's info["cost"] is the paper's box
    np.testing.assert_array_equal(ep["cost_paper"], paper)
    np.testing.assert_array_equal(ep["cost_release"], release)
    assert m["eval/cost_return_paper"] == m["eval/cost_return"] == pytest.approx(paper.sum(1).mean(), rel=1e-6)
    assert m["eval/cost_return_release"] == pytest.approx(release.sum(1).mean(), rel=1e-6)
    assert m["eval/violation_share_release"] == (release.sum(1) > 0).mean()


def test_a_runs_summary_carries_both_boxes_of_its_final_episodes(tmp_path: Path, one_torch_thread: None) -> None:
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.train import train

    run = tmp_path / "run"
    train(resolve_config("wgcsl", "push", "0.5-0.5", 0, "smoke"), run)
    final = json.loads((run / "summary.json").read_text())["final"]
    with np.load(run / "evals" / "final.npz") as ep:
        for box in ("paper", "release"):
            costs = numpy_costs("push", box, ep["ag"], ep["goal"], ep["obstacle"])
            assert final[f"eval/cost_return_{box}"] == pytest.approx(costs.sum(1).mean(), rel=1e-6)
            np.testing.assert_array_equal(ep[f"cost_{box}"], costs)


def test_datasets_info_reports_both_boxes(capsys: pytest.CaptureFixture[str]) -> None:
    from rbsl_lab.cli import main
    from rbsl_lab.data import load

    path = Path(__file__).resolve().parents[1] / "datasets" / "push_expert.npz"
    ds = load(path)
    # the dataset's steps: g holds the goal of each step; Push's release box has no goal rule
    by_hand = {
        box: numpy_costs("push", box, ds.ag, ds.g[:, 0], ds.obstacle).sum(1).mean() for box in ("paper", "release")
    }
    assert main(["datasets", "info", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {
        x.split()[0]: x.split() for x in lines[lines.index(next(x for x in lines if "cost on each box" in x)) + 2 :]
    }
    assert float(rows["paper"][-2]) == pytest.approx(by_hand["paper"], abs=0.005) and rows["paper"][1] == "*"
    assert float(rows["release"][-2]) == pytest.approx(by_hand["release"], abs=0.005)
    assert by_hand["paper"] > 10 * by_hand["release"] > 0  # 6.48 against 0.11 (issue 21)
