"""``check(your_function)``: run a student's function against the reference, case by case.

The function's name picks the exercise (or pass ``exercise=``). Every fixed case, then the
random ones, is run on a fresh copy of its inputs; the first case whose result differs in
shape, dtype kind or value (within the exercise's tolerance) fails, and the message names it,
shows the inputs (small ones), what was expected and what came back, and the hint. A function
that still raises ``NotImplementedError`` (an unfilled student stub) is "not done". The
reference's code is never shown.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from rbsl_lab.exercises.compare import compare
from rbsl_lab.exercises.registry import Case, Exercise, get_exercise

Status = Literal["pass", "fail", "not done"]


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check.

    Attributes:
        exercise: The exercise's name.
        status: ``"pass"``, ``"fail"`` or ``"not done"``.
        case: The failing case's name (``""`` unless it failed).
        message: What to show the student.
    """

    exercise: str
    status: Status
    case: str
    message: str

    @property
    def passed(self) -> bool:
        """Whether every case passed."""
        return self.status == "pass"


def show_value(x: Any) -> str:
    """A value as the messages show it (small arrays in full, large ones by shape and dtype)."""
    if isinstance(x, np.ndarray):
        if x.size > 24:
            return f"array of shape {x.shape}, dtype {x.dtype}"
        return np.array2string(x, precision=4, separator=", ", suppress_small=True).replace("\n", "")
    if isinstance(x, float):
        return f"{x:.6g}"
    return repr(x)


def failure_message(ex: Exercise, case: Case, why: str, expected: Any, got: Any) -> str:
    """What a failed case shows: the case, why, its inputs, expected and received values, the hint."""
    inputs = "\n".join(f"    {k} = {show_value(v)}" for k, v in case.inputs.items())
    return (
        f"✗ {ex.name}: case '{case.name}' failed: {why}\n"
        f"  inputs:\n{inputs}\n"
        f"  expected: {show_value(expected)}\n"
        f"  got:      {show_value(got)}\n"
        f"  hint: {ex.hint}"
    )


def _failure(ex: Exercise, case: Case, why: str, expected: Any, got: Any) -> CheckResult:
    return CheckResult(ex.name, "fail", case.name, failure_message(ex, case, why, expected, got))


def run_check(function: Callable[..., Any], exercise: str | None = None, seed: int = 0) -> CheckResult:
    """Check ``function`` against an exercise's reference on every case; never raises for the student's errors.

    Args:
        function: The student's function (called with the case's keyword arguments).
        exercise: The exercise's name (default: ``function.__name__``).
        seed: Seed of the random cases.

    Returns:
        The result (status, failing case, message).
    """
    ex = get_exercise(exercise or str(getattr(function, "__name__", "")))
    cases = ex.cases(seed)
    for case in cases:
        expected = ex.reference(**copy.deepcopy(case.inputs))
        try:
            got = function(**copy.deepcopy(case.inputs))
        except NotImplementedError:
            return CheckResult(
                ex.name, "not done", "", f"… {ex.name}: not done yet (the function still raises NotImplementedError)"
            )
        except Exception as exc:
            return _failure(ex, case, f"your function raised {type(exc).__name__}: {exc}", expected, "(an exception)")
        why = compare(expected, got, ex.atol)
        if why:
            return _failure(ex, case, why, expected, got)
    return CheckResult(
        ex.name, "pass", "", f"✓ {ex.name}: all {len(cases)} cases pass ({len(ex.fixed())} fixed, {ex.n_random} random)"
    )


def check(function: Callable[..., Any], exercise: str | None = None, seed: int = 0) -> None:
    """Check a student's function and print the outcome (see :func:`run_check`)."""
    print(run_check(function, exercise, seed).message)
