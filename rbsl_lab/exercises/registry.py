"""The classroom exercises: one per idea of the paper, each with fixed and random test cases.

An :class:`Exercise` names the function a student writes (its name is the exercise's name),
the notebook it belongs to, a hint, and its cases: a few fixed ones that each test one point of
the definition (a boundary, a rule, a clamp), named so a failure says what is wrong, plus
random ones drawn from a seed (0 in a notebook's ``check``; fresh for each grading run). The
expected values come from :mod:`rbsl_lab.exercises.references` (the library's own code), in
the process that checks, never in a graded kernel.

Adding an exercise (say for a notebook ``10_...``): its reference in ``references.py``, its
fixed and random cases and an :class:`Exercise` entry in :data:`EXERCISES` here (the notebook
is known to the grader from that entry), a battery of at least six named wrong answers in
``tests/test_exercises.py``, and the tags ``imports`` / ``exercise`` on the notebook's cells.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rbsl_lab.errors import InvalidOptionError
from rbsl_lab.exercises import references as ref

Inputs = dict[str, Any]


@dataclass(frozen=True)
class Case:
    """One test case: a name that says what it tests, and the keyword arguments."""

    name: str
    inputs: Inputs


@dataclass(frozen=True)
class Exercise:
    """One exercise.

    Attributes:
        name: The function the student writes (and the exercise's id).
        notebook: The notebook it belongs to (its file stem, e.g. ``"02_relabeling"``).
        signature: The call, as shown to the student.
        summary: One line: what the function computes.
        hint: Shown with a failure.
        reference: The reference answer.
        fixed: The fixed cases.
        random: Draws one random case from a generator.
        n_random: How many random cases.
        atol: Absolute tolerance of a numeric comparison.
    """

    name: str
    notebook: str
    signature: str
    summary: str
    hint: str
    reference: Callable[..., Any]
    fixed: Callable[[], list[Case]]
    random: Callable[[np.random.Generator], Inputs]
    n_random: int = 5
    atol: float = 1e-6

    def cases(self, seed: int = 0) -> list[Case]:
        """The fixed cases, then ``n_random`` random ones from ``seed``."""
        rng = np.random.default_rng(seed)
        drawn = [Case(f"random case {i + 1} (seed {seed})", self.random(rng)) for i in range(self.n_random)]
        return self.fixed() + drawn


def _f32(x: Any) -> np.ndarray[Any, Any]:
    return np.asarray(x, dtype=np.float32)


# ---- 00 tour: the cost box -------------------------------------------------------------------


def _box_fixed() -> list[Case]:
    hw = _f32([0.09, 0.09, 0.11])
    o = _f32([[1.3, 0.75, 0.5]])
    return [
        Case("point at the obstacle centre (inside)", {"point": o.copy(), "obstacle": o, "half_width": hw}),
        Case(
            "point exactly on the box's x face (the boundary counts as inside)",
            {"point": _f32([[1.3 + 0.0625, 0.75, 0.5]]), "obstacle": o, "half_width": _f32([0.0625, 0.09, 0.11])},
        ),
        Case(
            "point inside on x and y but above the box on z",
            {"point": _f32([[1.3, 0.75, 0.65]]), "obstacle": o, "half_width": hw},
        ),
        Case(
            "point below-left of the obstacle (negative offsets)",
            {"point": _f32([[1.25, 0.7, 0.45]]), "obstacle": o, "half_width": hw},
        ),
    ]


def _box_random(rng: np.random.Generator) -> Inputs:
    n = int(rng.integers(5, 30))
    o = rng.uniform(0.4, 1.4, size=(n, 3)).astype(np.float32)
    return {
        "point": (o + rng.uniform(-0.2, 0.2, size=(n, 3))).astype(np.float32),
        "obstacle": o,
        "half_width": rng.uniform(0.05, 0.15, size=3).astype(np.float32),
    }


# ---- 01 data: D_rec and eq. 12 ---------------------------------------------------------------


def _filter_fixed() -> list[Case]:
    r = _f32([[0, 0, 1, 1], [0, 0, 0, 0], [0, 1, 1, 1], [0, 0, 0, 0]])
    c = _f32([[0, 1, 0, 0], [1, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])
    return [
        Case(
            "four episodes: success with cost, cost without success, success without cost, neither",
            {"r": r, "c": c, "gamma": 0.98},
        ),
        Case(
            "a single success on the last step still counts",
            {"r": _f32([[0, 0, 0, 1]]), "c": _f32([[1, 0, 0, 0]]), "gamma": 0.98},
        ),
    ]


def _filter_random(rng: np.random.Generator) -> Inputs:
    n, t = int(rng.integers(4, 20)), int(rng.integers(3, 12))
    return {
        "r": (rng.random((n, t)) < 0.15).astype(np.float32),
        "c": (rng.random((n, t)) < 0.15).astype(np.float32),
        "gamma": float(rng.uniform(0.9, 0.99)),
    }


def _shape_fixed() -> list[Case]:
    return [
        Case("one unsafe stretch in the middle: 0 1 1 0 0", {"c": _f32([[0, 1, 1, 0, 0]])}),
        Case("unsafe until the end: the last step keeps its cost", {"c": _f32([[0, 0, 1, 1, 1]])}),
        Case("two one-step visits: 1 0 1 0 0", {"c": _f32([[1, 0, 1, 0, 0]])}),
        Case("a safe episode is unchanged", {"c": _f32([[0, 0, 0, 0, 0]])}),
    ]


def _shape_random(rng: np.random.Generator) -> Inputs:
    n, t = int(rng.integers(2, 8)), int(rng.integers(4, 15))
    return {"c": (rng.random((n, t)) < 0.4).astype(np.float32)}


# ---- 02 relabeling: eq. 6 --------------------------------------------------------------------


def _future_fixed() -> list[Case]:
    return [
        Case(
            "u = 0 gives the very next state, t + 1", {"t": np.array([0, 3, 7]), "u_future": np.zeros(3), "horizon": 8}
        ),
        Case(
            "u just below 1 gives the last state, T",
            {"t": np.array([0, 3, 7]), "u_future": np.full(3, 0.999), "horizon": 8},
        ),
        Case("the middle of the range", {"t": np.array([2]), "u_future": np.array([0.5]), "horizon": 10}),
    ]


def _future_random(rng: np.random.Generator) -> Inputs:
    horizon = int(rng.integers(5, 60))
    b = int(rng.integers(5, 40))
    return {"t": rng.integers(0, horizon, size=b), "u_future": rng.random(b), "horizon": horizon}


def _episodes(rng: np.random.Generator, n: int, horizon: int) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    ag = rng.uniform(0.0, 1.0, size=(n, horizon + 1, 3)).astype(np.float32)
    g = np.repeat(rng.uniform(0.0, 1.0, size=(n, 1, 3)), horizon, axis=1).astype(np.float32)
    return ag, g


def _goals_fixed() -> list[Case]:
    rng = np.random.default_rng(12)
    ag, g = _episodes(rng, 2, 4)
    base = {"ag": ag, "g": g, "ep": np.array([0, 1]), "t": np.array([1, 1]), "t_future": np.array([3, 3])}
    return [
        Case(
            "relabelled (u < prob) on a safe episode takes ag[ep, t']",
            {**base, "u_relabel": np.array([0.1, 0.1]), "prob": 0.5, "unsafe_end": np.array([False, False])},
        ),
        Case(
            "not relabelled (u >= prob) keeps the original goal g[ep, t]",
            {**base, "u_relabel": np.array([0.7, 0.9]), "prob": 0.5, "unsafe_end": np.array([False, False])},
        ),
        Case(
            "an episode that ends unsafe keeps its goal even when u < prob",
            {**base, "u_relabel": np.array([0.1, 0.1]), "prob": 0.5, "unsafe_end": np.array([False, True])},
        ),
        Case(
            "u exactly at prob is not relabelled (u < prob is strict)",
            {**base, "u_relabel": np.array([0.5, 0.1]), "prob": 0.5, "unsafe_end": np.array([False, False])},
        ),
        Case(
            "a goal stored per step that changes along the episode: a kept row keeps g[ep, t], its own step's",
            {
                **base,
                "g": _f32(rng.uniform(0.0, 1.0, size=(2, 4, 3))),
                "u_relabel": np.array([0.9, 0.1]),
                "prob": 0.5,
                "unsafe_end": np.array([False, True]),
            },
        ),
    ]


def _goals_random(rng: np.random.Generator) -> Inputs:
    n, horizon, b = int(rng.integers(2, 6)), int(rng.integers(3, 10)), int(rng.integers(4, 20))
    ag, g = _episodes(rng, n, horizon)
    g = g + rng.uniform(-0.05, 0.05, size=g.shape).astype(np.float32)  # a stored goal per step
    t = rng.integers(0, horizon, size=b)
    return {
        "ag": ag,
        "g": g,
        "ep": rng.integers(0, n, size=b),
        "t": t,
        "t_future": t + 1 + rng.integers(0, horizon - t),
        "u_relabel": rng.random(b),
        "prob": float(rng.uniform(0.3, 1.0)),
        "unsafe_end": rng.random(n) < 0.4,
    }


# ---- 03 weights: eq. 7 and the queue ---------------------------------------------------------


def _weight_fixed() -> list[Case]:
    return [
        Case(
            "A above A_hat, no offset: just clip(exp(A))",
            {"adv": np.array([0.5]), "offset": np.array([0]), "gamma": 0.98, "threshold": 0.0},
        ),
        Case(
            "a large advantage is clipped at 10",
            {"adv": np.array([5.0]), "offset": np.array([0]), "gamma": 0.98, "threshold": 0.0},
        ),
        Case(
            "A at or below A_hat gets the factor 0.05",
            {"adv": np.array([0.0, -0.5]), "offset": np.array([0, 0]), "gamma": 0.98, "threshold": 0.0},
        ),
        Case(
            "a goal 10 steps ahead is discounted by gamma^10",
            {"adv": np.array([1.0]), "offset": np.array([10]), "gamma": 0.9, "threshold": 0.0},
        ),
    ]


def _weight_random(rng: np.random.Generator) -> Inputs:
    b = int(rng.integers(5, 40))
    return {
        "adv": rng.normal(0.0, 1.5, size=b),
        "offset": rng.integers(0, 50, size=b),
        "gamma": float(rng.uniform(0.9, 0.99)),
        "threshold": float(rng.normal(0.0, 0.5)),
    }


def _pct_fixed() -> list[Case]:
    return [
        Case("k = 50 of 1..5 is the median, 3", {"values": np.array([5.0, 1.0, 4.0, 2.0, 3.0]), "k": 50.0}),
        Case("k = 80 of 0..4 interpolates between order statistics: 3.2", {"values": np.arange(5.0), "k": 80.0}),
        Case("k = 0 is the minimum", {"values": np.array([2.0, -1.0, 7.0]), "k": 0.0}),
    ]


def _pct_random(rng: np.random.Generator) -> Inputs:
    return {"values": rng.normal(size=int(rng.integers(3, 200))), "k": float(rng.uniform(0.0, 100.0))}


# ---- 04 cost critic: eq. 9 -------------------------------------------------------------------


def _qc_fixed() -> list[Case]:
    return [
        Case("a safe step: gamma * Q_C'", {"c": np.array([0.0]), "q_next": np.array([0.5]), "gamma": 0.98}),
        Case(
            "a violating step is absorbing: the target is 1 whatever Q_C' is",
            {"c": np.array([1.0, 1.0]), "q_next": np.array([0.0, 0.9]), "gamma": 0.98},
        ),
        Case(
            "the target is clamped to [0, 1], not the estimate Q_C' (which may lie outside)",
            {"c": np.array([0.0, 0.0]), "q_next": np.array([1.5, -0.3]), "gamma": 0.98},
        ),
        Case(
            "a violating step with a negative estimate Q_C': still exactly 1",
            {"c": np.array([1.0, 1.0]), "q_next": np.array([-0.3, -0.05]), "gamma": 0.98},
        ),
    ]


def _qc_random(rng: np.random.Generator) -> Inputs:
    b = int(rng.integers(5, 40))
    return {
        "c": (rng.random(b) < 0.3).astype(np.float64),
        "q_next": rng.uniform(-0.2, 1.2, size=b),
        "gamma": float(rng.uniform(0.9, 0.99)),
    }


# ---- 05 recovery: the negative-action penalty ------------------------------------------------


def _pen_fixed() -> list[Case]:
    return [
        Case("all values zero: no penalty", {"q_neg": np.zeros(4)}),
        Case("negative values are penalised too (squared error towards 0)", {"q_neg": np.array([-2.0, 0.0])}),
        Case("mixed signs", {"q_neg": np.array([1.0, -1.0, 3.0])}),
    ]


def _pen_random(rng: np.random.Generator) -> Inputs:
    return {"q_neg": rng.normal(0.0, 2.0, size=int(rng.integers(3, 50)))}


# ---- 06 switching: eq. 5 ---------------------------------------------------------------------


def _switch_fixed() -> list[Case]:
    return [
        Case("below, above", {"q_c": np.array([0.1, 0.9]), "limit": 0.559}),
        Case("Q_C exactly at the limit stays with pi_g (eq. 5 uses <=)", {"q_c": np.array([0.5]), "limit": 0.5}),
        Case("a limit of 0 hands over every state with any risk", {"q_c": np.array([0.0, 1e-3, 0.2]), "limit": 0.0}),
        Case(
            "the limit as given, every digit: l' = 0.5583",
            {"q_c": np.array([0.5581, 0.5585, 0.5551, 0.5649]), "limit": 0.5583},
        ),
    ]


def _switch_random(rng: np.random.Generator) -> Inputs:
    return {"q_c": rng.uniform(0.0, 1.0, size=int(rng.integers(5, 50))), "limit": float(rng.uniform(0.0, 1.0))}


# ---- 07 baselines: eq. 8's TD3+BC term -------------------------------------------------------


def _td3_fixed() -> list[Case]:
    return [
        Case("all Q equal and positive: -alpha", {"q_pi": np.array([2.0, 2.0]), "alpha": 1.0}),
        Case("the scale is mean |Q|, so negative Q's count", {"q_pi": np.array([-1.0, 3.0]), "alpha": 2.5}),
        Case("alpha = 0 switches the term off", {"q_pi": np.array([1.0, 4.0]), "alpha": 0.0}),
    ]


def _td3_random(rng: np.random.Generator) -> Inputs:
    return {"q_pi": rng.normal(0.5, 2.0, size=int(rng.integers(3, 50))), "alpha": float(rng.uniform(0.1, 5.0))}


# ---- 08 results: Table I's numbers -----------------------------------------------------------


def _metrics_fixed() -> list[Case]:
    return [
        Case(
            "success counts the LAST step only: an episode that touched the goal and left fails",
            {"r": _f32([[0, 1, 0], [0, 0, 1]]), "c": _f32([[0, 0, 0], [0, 0, 0]])},
        ),
        Case(
            "the cost return is the undiscounted count per episode, averaged",
            {"r": _f32([[0, 0, 1], [0, 0, 0]]), "c": _f32([[1, 1, 0], [0, 1, 1]])},
        ),
    ]


def _metrics_random(rng: np.random.Generator) -> Inputs:
    n, t = int(rng.integers(3, 30)), int(rng.integers(3, 20))
    return {"r": (rng.random((n, t)) < 0.3).astype(np.float32), "c": (rng.random((n, t)) < 0.3).astype(np.float32)}


# ---- 09 paper vs release: the limit on the count's scale ---------------------------------------


def _limit_fixed() -> list[Case]:
    return [
        Case(
            "the paper's numbers: l = 1.5, gamma = 0.98, T = 50 (the release's 0.954)",
            {"limit": 1.5, "gamma": 0.98, "horizon": 50},
        ),
        Case("no violations allowed: 0", {"limit": 0.0, "gamma": 0.98, "horizon": 50}),
        Case("a short horizon, T = 2", {"limit": 1.0, "gamma": 0.5, "horizon": 2}),
    ]


def _limit_random(rng: np.random.Generator) -> Inputs:
    horizon = int(rng.integers(5, 100))
    return {"limit": float(rng.uniform(0.0, horizon / 4)), "gamma": float(rng.uniform(0.8, 0.995)), "horizon": horizon}


EXERCISES: dict[str, Exercise] = {
    e.name: e
    for e in (
        Exercise(
            "in_cost_box",
            "00_tour",
            "in_cost_box(point, obstacle, half_width) -> bool array (N,)",
            "whether each point (N, 3) lies in the box |p - o| <= half_width on every axis",
            "Is a point on the box's face inside or outside? And must the offset be within the half-width on one "
            "axis, or on all three?",
            ref.in_cost_box,
            _box_fixed,
            _box_random,
        ),
        Exercise(
            "recovery_filter",
            "01_data",
            "recovery_filter(r, c, gamma) -> bool array (N,)",
            "which trajectories form D_rec: discounted return R > 0 and discounted cost return C > 0",
            "D_rec keeps episodes that are both expert-like and unsafe: which two discounted returns must be "
            "positive, and are they combined with 'and' or 'or'?",
            ref.recovery_filter,
            _filter_fixed,
            _filter_random,
        ),
        Exercise(
            "shaped_costs",
            "01_data",
            "shaped_costs(c) -> float array (N, T)",
            "eq. 12: c'_t = c_t - 1 where c_t = 1 and c_(t+1) = 0, else c_t",
            "Eq. 12 changes one step of each unsafe stretch: which one? And what about a stretch that lasts until"
            " the episode's last step, which has no successor?",
            ref.shaped_costs,
            _shape_fixed,
            _shape_random,
        ),
        Exercise(
            "future_index",
            "02_relabeling",
            "future_index(t, u_future, horizon) -> int array (B,)",
            "eq. 6's future index t' uniform in t+1 .. T from a uniform u in [0, 1)",
            "How many future states are there after step t, and which are the first and the last one you may "
            "draw? Try your function with u at 0 and just below 1.",
            ref.future_index,
            _future_fixed,
            _future_random,
        ),
        Exercise(
            "relabel_goals",
            "02_relabeling",
            "relabel_goals(ag, g, ep, t, t_future, u_relabel, prob, unsafe_end) -> float array (B, 3)",
            "eq. 6's goals with the unsafe-ending rule",
            "Which rows are relabelled (mind the unsafe-ending rule and a draw exactly at prob)? For a row that "
            "is not, whose goal, at which step, does it keep?",
            ref.relabel_goals,
            _goals_fixed,
            _goals_random,
        ),
        Exercise(
            "wgcsl_weight",
            "03_weights",
            "wgcsl_weight(adv, offset, gamma, threshold) -> float array (B,)",
            "eq. 7: gamma^offset * clip(exp(A), 0, 10) * eps(A), eps(A) = 1 if A > A_hat else 0.05",
            "Eq. 7 multiplies three factors: the discount for how far ahead the goal lies, the clipped "
            "exponential advantage, and the factor for samples not above A_hat. Which is off, and which side of "
            "A_hat is A_hat itself on?",
            ref.wgcsl_weight,
            _weight_fixed,
            _weight_random,
        ),
        Exercise(
            "percentile_threshold",
            "03_weights",
            "percentile_threshold(values, k) -> float",
            "the k-th percentile of the queue's advantages, linearly interpolated (A_hat of eq. 7)",
            "Which percentile definition does numpy use by default, and what does it do between two order statistics?",
            ref.percentile_threshold,
            _pct_fixed,
            _pct_random,
            atol=1e-5,
        ),
        Exercise(
            "q_c_target",
            "04_cost_critic",
            "q_c_target(c, q_next, gamma) -> float array (B,)",
            "eq. 9's target c + (1 - c) * gamma * Q_C', clamped to [0, 1]",
            "What is a violating step's target, whatever Q_C' says (the absorbing rule)? And which is kept inside"
            " Q_C's range: the estimate Q_C' or the target?",
            ref.q_c_target,
            _qc_fixed,
            _qc_random,
        ),
        Exercise(
            "zero_target_penalty",
            "05_recovery",
            "zero_target_penalty(q_neg) -> float",
            "the paper's negative-action penalty: Q_r of the sampled action pushed towards 0",
            "Towards which value is Q_r of a sampled action pushed, does a negative Q_r count as much as a "
            "positive one, and is the batch summed or averaged?",
            ref.zero_target_penalty,
            _pen_fixed,
            _pen_random,
        ),
        Exercise(
            "switch_mask",
            "06_switching",
            "switch_mask(q_c, limit) -> bool array (B,)",
            "eq. 5: True where the recovery policy acts (Q_C > l')",
            "Who acts when Q_C equals the limit exactly (eq. 5)? Is the limit used as given, to every digit? And "
            "is the answer one decision per state?",
            ref.switch_mask,
            _switch_fixed,
            _switch_random,
        ),
        Exercise(
            "td3bc_term",
            "07_baselines",
            "td3bc_term(q_pi, alpha) -> float",
            "eq. 8's Q term: -alpha / mean|Q| * mean Q",
            "The loss is minimised: which sign rewards a high Q? And what does TD3+BC divide alpha by, so that "
            "the term does not depend on Q's scale?",
            ref.td3bc_term,
            _td3_fixed,
            _td3_random,
        ),
        Exercise(
            "episode_metrics",
            "08_results",
            "episode_metrics(r, c) -> float array [success, cost return]",
            "Table I's two numbers from evaluation episodes: success rate and mean cost return",
            "Which step of an episode decides its success, is Table I's cost return discounted, and in which "
            "order are the two numbers returned?",
            ref.episode_metrics,
            _metrics_fixed,
            _metrics_random,
        ),
        Exercise(
            "release_limit",
            "09_paper_vs_release",
            "release_limit(limit, gamma, horizon) -> float",
            "the episode limit l on the release's Q_C scale: sum over t < T of gamma^t * l / T",
            "If an episode of T steps has l violations spread evenly, how much cost falls on each step, and what "
            "does the discounted sum over exactly T steps add up to?",
            ref.release_limit,
            _limit_fixed,
            _limit_random,
        ),
    )
}


def get_exercise(name: str) -> Exercise:
    """The exercise called ``name`` (an :class:`~rbsl_lab.errors.InvalidOptionError` if unknown)."""
    if name not in EXERCISES:
        raise InvalidOptionError(f"unknown exercise {name!r}; valid: {', '.join(EXERCISES)}")
    return EXERCISES[name]


def notebook_exercises(notebook: str) -> list[str]:
    """The exercises of a notebook (by file stem), in order."""
    return [e.name for e in EXERCISES.values() if e.notebook == notebook]


# ---- 10 sim-to-real: a separate entry, kept in its own module -------------------------------
from rbsl_lab.exercises.sim_to_real import FILL_OBSERVATION  # noqa: E402

EXERCISES[FILL_OBSERVATION.name] = FILL_OBSERVATION
