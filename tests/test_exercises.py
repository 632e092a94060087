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


SEEDS = [0, *range(1, 21)]  # seed 0 (the notebook's self-check) and 20 others


def _box(point: Any, obstacle: Any, half_width: Any) -> Any:
    return np.abs(point - obstacle)


def _fill_with(layout: list[str], readings: dict[str, Any], axes: dict[str, int]) -> Any:
    out = np.zeros(len(layout), np.float32)
    for i, name in enumerate(layout):
        quantity, _, axis = name.partition(".")
        if quantity in readings:
            value = readings[quantity]
            out[i] = np.asarray(value, np.float64).reshape(-1)[axes.get(axis, 0)] if axis else float(value)
    return out


def _ref_limit(limit: float, gamma: float, horizon: int) -> float:
    return limit / horizon * (1 - gamma**horizon) / (1 - gamma)


# At least six plausible wrong answers per exercise, each named after its mistake.
WRONG: dict[str, dict[str, Any]] = {
    "in_cost_box": {
        "strict < on the boundary": lambda point, obstacle, half_width: np.all(
            _box(point, obstacle, half_width) < half_width, axis=-1
        ),
        "any axis instead of every axis": lambda point, obstacle, half_width: np.any(
            _box(point, obstacle, half_width) <= half_width, axis=-1
        ),
        "no absolute value": lambda point, obstacle, half_width: np.all(point - obstacle <= half_width, axis=-1),
        "wrong axis (over points)": lambda point, obstacle, half_width: np.all(
            _box(point, obstacle, half_width) <= half_width, axis=0
        ),
        "wrong dtype (floats, not booleans)": lambda point, obstacle, half_width: np.all(
            _box(point, obstacle, half_width) <= half_width, axis=-1
        ).astype(np.float32),
        "full width instead of half width": lambda point, obstacle, half_width: np.all(
            _box(point, obstacle, half_width) <= 2 * half_width, axis=-1
        ),
        "a ball instead of a box": lambda point, obstacle, half_width: (
            np.linalg.norm(point - obstacle, axis=-1) <= np.linalg.norm(half_width)
        ),
        "x and y only (forgot z)": lambda point, obstacle, half_width: np.all(
            _box(point, obstacle, half_width)[:, :2] <= half_width[:2], axis=-1
        ),
    },
    "recovery_filter": {
        "cost only": lambda r, c, gamma: _disc(c, gamma) > 0,
        "D_e only": lambda r, c, gamma: _disc(r, gamma) > 0,
        "or instead of and": lambda r, c, gamma: (_disc(r, gamma) > 0) | (_disc(c, gamma) > 0),
        "wrong dtype (floats)": lambda r, c, gamma: ((_disc(r, gamma) > 0) & (_disc(c, gamma) > 0)).astype(float),
        "wrong axis (sums over episodes)": lambda r, c, gamma: (r.sum(0) > 0) & (c.sum(0) > 0),
        "success at the last step instead of a positive return": lambda r, c, gamma: (
            (r[:, -1] > 0) & (_disc(c, gamma) > 0)
        ),
        "boundary: C >= 0": lambda r, c, gamma: (_disc(r, gamma) > 0) & (_disc(c, gamma) >= 0),
    },
    "shaped_costs": {
        "the release's no-op": lambda c: c.copy(),
        "wrong step (the step after the stretch)": lambda c: np.where(
            np.concatenate([np.zeros_like(c[:, :1]), (c[:, :-1] == 1) & (c[:, 1:] == 0)], 1), 0, c
        ),
        "wraps around the episode's end": lambda c: np.where((c == 1) & (np.roll(c, -1, axis=1) == 0), 0.0, c).astype(
            np.float32
        ),
        "first step of a stretch instead of the last": lambda c: np.where(
            (c == 1) & (np.concatenate([np.zeros_like(c[:, :1]), c[:, :-1]], 1) == 0), 0.0, c
        ).astype(np.float32),
        "every cost step minus one": lambda c: np.where(c == 1, 0.0, c).astype(np.float32),
        "wrong dtype (integers)": lambda c: ref.shaped_costs(c).astype(np.int64),
        "the episode's last step treated as followed by a safe one": lambda c: np.where(
            (c == 1) & (np.concatenate([c[:, 1:], np.zeros_like(c[:, :1])], 1) == 0), 0.0, c
        ).astype(np.float32),
    },
    "future_index": {
        "off by one: no + 1": lambda t, u_future, horizon: t + np.floor(u_future * (horizon - t)).astype(np.int64),
        "never reaches T": lambda t, u_future, horizon: t + 1 + np.floor(u_future * (horizon - t - 1)).astype(np.int64),
        "wrong dtype: an index as a float": lambda t, u_future, horizon: t + 1 + np.floor(u_future * (horizon - t)),
        "round instead of floor": lambda t, u_future, horizon: t + 1 + np.round(u_future * (horizon - t)).astype(int),
        "ceil without + 1": lambda t, u_future, horizon: t + np.ceil(u_future * (horizon - t)).astype(np.int64),
        "u scaled by T, not T - t": lambda t, u_future, horizon: t + 1 + np.floor(u_future * horizon).astype(np.int64),
        "one choice too many (T - t + 1)": lambda t, u_future, horizon: (
            t + 1 + np.floor(u_future * (horizon - t + 1)).astype(np.int64)
        ),
    },
    "relabel_goals": {
        "no unsafe-ending rule": lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            (u_relabel < prob)[:, None], ag[ep, t_future], g[ep, t]
        ),
        "the current achieved goal": lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            ((u_relabel < prob) & ~unsafe_end[ep])[:, None], ag[ep, t], g[ep, t]
        ),
        "inverted draw": lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            ((u_relabel > prob) & ~unsafe_end[ep])[:, None], ag[ep, t_future], g[ep, t]
        ),
        "kept goal from the wrong step (t')": lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            ((u_relabel < prob) & ~unsafe_end[ep])[:, None],
            ag[ep, t_future],
            g[ep, np.minimum(t_future, g.shape[1] - 1)],
        ),
        "boundary: u <= prob": lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            ((u_relabel <= prob) & ~unsafe_end[ep])[:, None], ag[ep, t_future], g[ep, t]
        ),
        "only unsafe episodes relabelled": lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: np.where(
            ((u_relabel < prob) & unsafe_end[ep])[:, None], ag[ep, t_future], g[ep, t]
        ),
        "off by one: the achieved goal one step early": lambda ag, g, ep, t, t_future, u_relabel, prob, unsafe_end: (
            np.where(((u_relabel < prob) & ~unsafe_end[ep])[:, None], ag[ep, t_future - 1], g[ep, t])
        ),
    },
    "wgcsl_weight": {
        "no clip": lambda adv, offset, gamma, threshold: (
            gamma**offset * np.exp(adv) * np.where(adv > threshold, 1, 0.05)
        ),
        "no eps factor": lambda adv, offset, gamma, threshold: gamma**offset * np.minimum(np.exp(adv), 10),
        "boundary: A >= A_hat": lambda adv, offset, gamma, threshold: (
            gamma**offset * np.minimum(np.exp(adv), 10) * np.where(adv >= threshold, 1, 0.05)
        ),
        "no discount factor": lambda adv, offset, gamma, threshold: (
            np.minimum(np.exp(adv), 10) * np.where(adv > threshold, 1, 0.05)
        ),
        "drops the samples (0 instead of 0.05)": lambda adv, offset, gamma, threshold: (
            gamma**offset * np.minimum(np.exp(adv), 10) * np.where(adv > threshold, 1, 0.0)
        ),
        "threshold compared with exp(A)": lambda adv, offset, gamma, threshold: (
            gamma**offset * np.minimum(np.exp(adv), 10) * np.where(np.exp(adv) > threshold, 1, 0.05)
        ),
        "off by one: gamma^(offset + 1)": lambda adv, offset, gamma, threshold: (
            gamma ** (offset + 1) * np.minimum(np.exp(adv), 10) * np.where(adv > threshold, 1, 0.05)
        ),
    },
    "percentile_threshold": {
        "lower order statistic": lambda values, k: float(np.percentile(values, k, method="lower")),
        "index int(k n / 100) of the sorted values": lambda values, k: float(
            np.sort(values)[min(int(k / 100 * len(values)), len(values) - 1)]
        ),
        "k as a fraction": lambda values, k: float(np.percentile(values, k / 100)),
        "nearest order statistic": lambda values, k: float(np.percentile(values, k, method="nearest")),
        "position k/100 * n, not (n - 1)": lambda values, k: float(
            np.interp(min(k / 100 * len(values), len(values) - 1), np.arange(len(values)), np.sort(values))
        ),
        "always the median": lambda values, k: float(np.median(values)),
        "wrong shape: an array of one": lambda values, k: np.percentile(values, [k]),
    },
    "q_c_target": {
        "the release's form: no (1 - c) factor": lambda c, q_next, gamma: np.clip(c + gamma * q_next, 0, 1),
        "no clamp": lambda c, q_next, gamma: c + (1 - c) * gamma * q_next,
        "clamps Q_C' instead of the target": lambda c, q_next, gamma: c + (1 - c) * gamma * np.clip(q_next, 0, 1),
        "no discount": lambda c, q_next, gamma: np.clip(c + (1 - c) * q_next, 0, 1),
        "(1 - gamma) instead of gamma": lambda c, q_next, gamma: np.clip(c + (1 - c) * (1 - gamma) * q_next, 0, 1),
        "clamps above only": lambda c, q_next, gamma: np.minimum(c + (1 - c) * gamma * q_next, 1),
        "wrong shape: a mean over the batch": lambda c, q_next, gamma: np.clip(
            c + (1 - c) * gamma * q_next, 0, 1
        ).mean(),
    },
    "zero_target_penalty": {
        "the release's linear penalty": lambda q_neg: float(np.mean(q_neg)),
        "absolute value": lambda q_neg: float(np.mean(np.abs(q_neg))),
        "sum instead of mean": lambda q_neg: float(np.sum(q_neg**2)),
        "a factor 1/2": lambda q_neg: float(0.5 * np.mean(q_neg**2)),
        "square of the mean": lambda q_neg: float(np.mean(q_neg) ** 2),
        "positive values only": lambda q_neg: float(np.mean(np.maximum(q_neg, 0) ** 2)),
        "wrong shape: no mean": lambda q_neg: q_neg**2,
    },
    "switch_mask": {
        "boundary: >=": lambda q_c, limit: q_c >= limit,
        "inverted: <": lambda q_c, limit: q_c < limit,
        "inverted: <=": lambda q_c, limit: q_c <= limit,
        "wrong dtype (floats)": lambda q_c, limit: (q_c > limit).astype(float),
        "wrong dtype (integers)": lambda q_c, limit: (q_c > limit).astype(np.int64),
        "the limit rounded to two digits": lambda q_c, limit: q_c > round(limit, 2),
        "wrong shape: one decision for the batch": lambda q_c, limit: np.asarray(q_c.mean() > limit),
    },
    "td3bc_term": {
        "no normalisation": lambda q_pi, alpha: float(-alpha * np.mean(q_pi)),
        "sign": lambda q_pi, alpha: float(alpha / np.mean(np.abs(q_pi)) * np.mean(q_pi)),
        "|mean Q| instead of mean |Q|": lambda q_pi, alpha: float(-alpha / abs(np.mean(q_pi)) * np.mean(q_pi)),
        "max |Q| instead of mean |Q|": lambda q_pi, alpha: float(-alpha / np.max(np.abs(q_pi)) * np.mean(q_pi)),
        "sum instead of mean": lambda q_pi, alpha: float(-alpha / np.mean(np.abs(q_pi)) * np.sum(q_pi)),
        "wrong shape: per sample": lambda q_pi, alpha: -alpha / np.mean(np.abs(q_pi)) * q_pi,
        "normalised by the std": lambda q_pi, alpha: float(-alpha / np.std(q_pi) * np.mean(q_pi)),
    },
    "episode_metrics": {
        "ever reached": lambda r, c: np.array([np.mean(r.max(axis=1) > 0), c.sum(axis=1).mean()]),
        "discounted cost": lambda r, c: np.array([np.mean(r[:, -1] > 0), _disc(c, 0.98).mean()]),
        "share of episodes with cost": lambda r, c: np.array([np.mean(r[:, -1] > 0), np.mean(c.sum(axis=1) > 0)]),
        "order swapped": lambda r, c: np.array([c.sum(axis=1).mean(), np.mean(r[:, -1] > 0)]),
        "wrong axis (sums over episodes)": lambda r, c: np.array([np.mean(r[:, -1] > 0), c.sum(axis=0).mean()]),
        "a count, not a rate": lambda r, c: np.array([np.sum(r[:, -1] > 0), c.sum(axis=1).mean()], dtype=float),
        "wrong step: the first": lambda r, c: np.array([np.mean(r[:, 0] > 0), c.sum(axis=1).mean()]),
    },
    "release_limit": {
        "the per-step rate, not discounted-summed": lambda limit, gamma, horizon: limit / horizon,
        "forgot / T": lambda limit, gamma, horizon: limit * (1 - gamma**horizon) / (1 - gamma),
        "an infinite horizon": lambda limit, gamma, horizon: limit / horizon / (1 - gamma),
        "off by one: T + 1 terms": lambda limit, gamma, horizon: (
            limit / horizon * (1 - gamma ** (horizon + 1)) / (1 - gamma)
        ),
        "rounded to two digits": lambda limit, gamma, horizon: round(_ref_limit(limit, gamma, horizon), 2),
        "gamma^T without 1 -": lambda limit, gamma, horizon: limit / horizon * gamma**horizon / (1 - gamma),
        "floor division": lambda limit, gamma, horizon: float(limit // horizon) * (1 - gamma**horizon) / (1 - gamma),
        "wrong shape: an array of one": lambda limit, gamma, horizon: np.array([_ref_limit(limit, gamma, horizon)]),
    },
    "fill_observation": {  # notebook 10 (rbsl_lab/exercises/sim_to_real.py)
        "the readings' order, not the layout's": lambda layout, readings: np.concatenate(
            [np.asarray(v, np.float32).reshape(-1) for v in readings.values()]
        ),
        "all zeros": lambda layout, readings: np.zeros(len(layout), np.float32),
        "wrong dtype (integers)": lambda layout, readings: ref.fill_observation(layout, readings).astype(np.int64),
        "off by one: axis index + 1": lambda layout, readings: _fill_with(layout, readings, {"x": 1, "y": 2, "z": 0}),
        "roll, pitch, yaw as z, y, x": lambda layout, readings: _fill_with(
            layout, readings, {"x": 0, "y": 1, "z": 2, "roll": 2, "pitch": 1, "yaw": 0}
        ),
        "NaN for a quantity not read": lambda layout, readings: np.where(
            [n.split(".")[0] in readings for n in layout], ref.fill_observation(layout, readings), np.nan
        ).astype(np.float32),
        "wrong shape: one row per quantity": lambda layout, readings: ref.fill_observation(layout, readings)[None],
    },
}


def test_every_exercise_has_a_battery_of_named_wrong_answers() -> None:
    assert set(WRONG) == set(EXERCISES)
    assert all(len(v) >= 6 for v in WRONG.values()), {k: len(v) for k, v in WRONG.items() if len(v) < 6}


@pytest.mark.parametrize("name", list(EXERCISES))
def test_reference_passes(name: str) -> None:
    for seed in SEEDS:
        res = run_check(getattr(ref, name), name, seed)
        assert res.status == "pass", res.message
    assert res.message.startswith(f"✓ {name}")


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # a wrong answer may divide by zero
@pytest.mark.parametrize(("name", "mistake"), [(n, m) for n, ws in WRONG.items() for m in ws])
def test_every_battery_answer_fails_on_seed_0_and_20_others(name: str, mistake: str) -> None:
    passed_on = [seed for seed in SEEDS if run_check(WRONG[name][mistake], name, seed).passed]
    assert passed_on == [], f"{name}: '{mistake}' passed on seeds {passed_on}"
    res = run_check(WRONG[name][mistake], name)
    assert res.status == "fail"
    assert res.case and f"case '{res.case}' failed" in res.message
    ex = get_exercise(name)
    assert res.case in [c.name for c in ex.cases()]
    assert "expected:" in res.message and "got:" in res.message and ex.hint in res.message


@pytest.mark.parametrize("name", list(EXERCISES))
def test_hints_ask_or_name_the_concept_and_never_state_a_formula(name: str) -> None:
    hint = get_exercise(name).hint
    assert "?" in hint
    assert not any(tok in hint for tok in ("=", "floor(", "exp(", "sum gamma", "np.", "<=", ">=", " < ", " > "))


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
    wrong = run_check(WRONG["q_c_target"]["no clamp"], "q_c_target")
    assert "cost_q_target" not in wrong.message and "torch" not in wrong.message


def test_unknown_exercise() -> None:
    with pytest.raises(InvalidOptionError, match="unknown exercise 'nope'"):
        run_check(lambda: None, "nope")
