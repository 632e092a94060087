"""Results tables from hand-made run summaries: mean and population std over seeds, goal progress."""

from __future__ import annotations

import math

import pytest

from rbsl_lab.results import aggregate, format_table


def _summary(seed: int, success: float, cost: float, progress: float | None, algo: str = "rbsl") -> dict[str, object]:
    final = {"eval/success": success, "eval/cost_return": cost, "eval/recovery_frac": 0.1 * seed}
    if progress is not None:
        final["eval/goal_progress"] = progress
    best = {"cycle": 10, "metrics": {**final, "eval/success": success + 0.1}}
    return {"task": "push", "mix": "0.5-0.5", "algo": algo, "variant": "paper", "seed": seed, "final": final,
            "best": best}  # fmt: skip


def test_aggregate_means_and_population_std() -> None:
    rows = [_summary(0, 0.2, 4.0, 0.5), _summary(1, 0.4, 8.0, 0.7), _summary(0, 0.0, 1.0, None, algo="wgcsl")]
    rbsl, wgcsl = sorted(aggregate(rows), key=lambda c: c.algo)
    assert (rbsl.algo, rbsl.seeds) == ("rbsl", (0, 1))
    # by hand: success mean 0.3, population std 0.1; cost 6 +- 2; progress 0.6; recovery (0 + 0.1) / 2
    assert (rbsl.success_mean, rbsl.success_std) == pytest.approx((0.3, 0.1))
    assert (rbsl.cost_mean, rbsl.cost_std) == pytest.approx((6.0, 2.0))
    assert rbsl.progress_mean == pytest.approx(0.6)
    assert rbsl.recovery_frac == pytest.approx(0.05)
    assert math.isnan(wgcsl.progress_mean)  # a run written before goal progress existed
    best = next(c for c in aggregate(rows, "best") if c.algo == "rbsl")
    assert best.success_mean == pytest.approx(0.4)
    text = format_table(aggregate(rows))
    line = next(x for x in text.splitlines() if " rbsl " in x)
    assert "0.300 +-0.100" in line and "6.00 +-2.00" in line and "0.600" in line
    # the paper's own numbers for PushObstacle 0.5-0.5 RbSL sit beside ours
    assert "0.883" in line and "0.553" in line
