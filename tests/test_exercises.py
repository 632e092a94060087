"""Each exercise's checker passes the reference and rejects plausible wrong answers by name."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rbsl_lab.errors import InvalidOptionError
from rbsl_lab.exercises import EXERCISES, check, get_exercise, run_check
from rbsl_lab.exercises import references as ref
from rbsl_lab.exercises.notebooks import STUB


def _disc(x: Any, gamma: float) -> Any:
    return (x * gamma ** np.arange(x.shape[-1])).sum(-1)


# Two or more plausible wrong answers per exercise, each a mistake a student could make.
WRONG: dict[str, list[Any]] = {
    "in_cost_box": [
        lambda point, obstacle, half_width: np.all(np.abs(point - obstacle) < half_width, axis=-1),  # strict
        lambda point, obstacle, half_width: np.any(np.abs(point - obstacle) <= half_width, axis=-1),  # any axis
        lambda point, obstacle, half_width: np.all(point - obstacle <= half_width, axis=-1),  # no abs
    ],
    "recovery_filter": [
        lambda r, c, gamma: _disc(c, gamma) > 0,  # cost only
        lambda r, c, gamma: _disc(r, gamma) > 0,  # D_e only
        lambda r, c, gamma: (_disc(r, gamma) > 0) | (_disc(c, gamma) > 0),  # or
    ],
    "shaped_costs": [
        lambda c: c.copy(),  # the release's no-op
        lambda c: np.where(np.concatenate([np.zeros_like(c[:, :1]), (c[:, :-1] == 1) & (c[:, 1:] == 0)], 1), 0, c),
        lambda c: np.where((c == 1) & (np.roll(c, -1, axis=1) == 0), 0.0, c).astype(np.float32),  # wraps around
    ],
    "future_index": [
        lambda t, u_future, horizon: t + np.floor(u_future * (horizon - t)).astype(np.int64),  # no +1
        lambda t, u_future, horizon: t + 1 + np.floor(u_future * (horizon - t - 1)).astype(np.int64),  # never T
    ],
    "relabel_goals": [
        lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            (u_relabel < prob)[:, None], ag[ep, t_future], g[ep, t]
        ),  # no unsafe-ending rule
        lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            ((u_relabel < prob) & ~unsafe_end[ep])[:, None], ag[ep, t], g[ep, t]
        ),  # the current achieved goal
        lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            ((u_relabel > prob) & ~unsafe_end[ep])[:, None], ag[ep, t_future], g[ep, t]
        ),  # inverted draw
    ],
    "wgcsl_weight": [
        lambda adv, offset, gamma, threshold: gamma**offset * np.exp(adv) * np.where(adv > threshold, 1, 0.05),
        lambda adv, offset, gamma, threshold: gamma**offset * np.minimum(np.exp(adv), 10),  # no eps
        lambda adv, offset, gamma, threshold: (
            gamma**offset * np.minimum(np.exp(adv), 10) * np.where(adv >= threshold, 1, 0.05)
        ),  # >=
    ],
    "percentile_threshold": [
        lambda values, k: float(np.percentile(values, k, method="lower")),
        lambda values, k: float(np.sort(values)[min(int(k / 100 * len(values)), len(values) - 1)]),
    ],
    "q_c_target": [
        lambda c, q_next, gamma: np.clip(c + gamma * q_next, 0, 1),  # the release's form
        lambda c, q_next, gamma: c + (1 - c) * gamma * q_next,  # no clamp
    ],
    "zero_target_penalty": [
        lambda q_neg: float(np.mean(q_neg)),  # the release's linear penalty
        lambda q_neg: float(np.mean(np.abs(q_neg))),
        lambda q_neg: float(np.sum(q_neg**2)),
    ],
    "switch_mask": [
        lambda q_c, limit: q_c >= limit,
        lambda q_c, limit: q_c < limit,
    ],
    "td3bc_term": [
        lambda q_pi, alpha: float(-alpha * np.mean(q_pi)),  # no normalisation
        lambda q_pi, alpha: float(alpha / np.mean(np.abs(q_pi)) * np.mean(q_pi)),  # sign
        lambda q_pi, alpha: float(-alpha / abs(np.mean(q_pi)) * np.mean(q_pi)),  # |mean| instead of mean||
    ],
    "episode_metrics": [
        lambda r, c: np.array([np.mean(r.max(axis=1) > 0), c.sum(axis=1).mean()]),  # ever reached
        lambda r, c: np.array([np.mean(r[:, -1] > 0), _disc(c, 0.98).mean()]),  # discounted cost
        lambda r, c: np.array([np.mean(r[:, -1] > 0), np.mean(c.sum(axis=1) > 0)]),  # share with cost
    ],
    "release_limit": [
        lambda limit, gamma, horizon: limit / horizon,  # the per-step rate, not discounted-summed
        lambda limit, gamma, horizon: limit * (1 - gamma**horizon) / (1 - gamma),  # forgot / T
        lambda limit, gamma, horizon: limit / horizon / (1 - gamma),  # an infinite horizon
    ],
    "fill_observation": [  # notebook 10 (rbsl_lab/exercises/sim_to_real.py)
        lambda layout, readings: np.concatenate([np.asarray(v, np.float32).reshape(-1) for v in readings.values()]),
        lambda layout, readings: np.zeros(len(layout), np.float32),
    ],
}


def test_every_exercise_has_wrong_answers_and_there_are_enough() -> None:
    assert set(WRONG) == set(EXERCISES)
    assert len(EXERCISES) >= 8
    assert all(len(v) >= 2 for v in WRONG.values())


@pytest.mark.parametrize("name", list(EXERCISES))
def test_reference_passes(name: str) -> None:
    res = run_check(getattr(ref, name), name)
    assert res.status == "pass", res.message
    assert res.message.startswith(f"✓ {name}")


@pytest.mark.parametrize(("name", "i"), [(n, i) for n, ws in WRONG.items() for i in range(len(ws))])
def test_wrong_answer_rejected_with_the_case_named(name: str, i: int) -> None:
    res = run_check(WRONG[name][i], name)
    assert res.status == "fail"
    assert res.case and f"case '{res.case}' failed" in res.message
    ex = get_exercise(name)
    assert res.case in [c.name for c in ex.cases()]
    assert "expected:" in res.message and "got:" in res.message and ex.hint in res.message


def test_stub_is_not_done_and_exception_is_a_clear_fail(capsys: pytest.CaptureFixture[str]) -> None:
    namespace: dict[str, Any] = {}
    exec(f"def switch_mask(q_c, limit):\n    {STUB[0]}\n    {STUB[1]}", namespace)  # the student stub
    check(namespace["switch_mask"])
    assert "switch_mask: not done" in capsys.readouterr().out

    def q_c_target(c: Any, q_next: Any, gamma: float) -> Any:
        return c[None] + q_next["x"]

    res = run_check(q_c_target)
    assert res.status == "fail" and "raised IndexError" in res.message
    assert res.case == get_exercise("q_c_target").fixed()[0].name


def test_wrong_shape_and_dtype_are_named() -> None:
    res = run_check(lambda q_c, limit: (q_c > limit).astype(float), "switch_mask")
    assert res.status == "fail" and "expected booleans" in res.message
    res = run_check(lambda c: c[:, :-1], "shaped_costs")
    assert res.status == "fail" and "shape" in res.message


def test_inputs_are_copied_and_reference_code_not_shown() -> None:
    def shaped_costs(c: Any) -> Any:
        out = ref.shaped_costs(c)
        c[:] = 7.0  # mutating the input must not change the expected value
        return out

    res = run_check(shaped_costs)
    assert res.passed
    wrong = run_check(WRONG["q_c_target"][0], "q_c_target")
    assert "cost_q_target" not in wrong.message and "torch" not in wrong.message


def test_unknown_exercise() -> None:
    with pytest.raises(InvalidOptionError, match="unknown exercise 'nope'"):
        run_check(lambda: None, "nope")
