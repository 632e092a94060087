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


def _show(x: Any) -> str:
    if isinstance(x, np.ndarray):
        if x.size > 24:
            return f"array of shape {x.shape}, dtype {x.dtype}"
        return np.array2string(x, precision=4, separator=", ", suppress_small=True).replace("\n", "")
    if isinstance(x, float):
        return f"{x:.6g}"
    return repr(x)


def _compare(expected: Any, got: Any, atol: float) -> str:
    """Why ``got`` differs from ``expected`` (``""`` if it does not)."""
    exp = np.asarray(expected)
    try:
        arr = np.asarray(got)
    except Exception as exc:
        return f"the result could not be read as an array ({type(exc).__name__})"
    if arr.shape != exp.shape:
        return f"shape {arr.shape}, expected {exp.shape}"
    if exp.dtype == bool:
        if arr.dtype != bool:
            return f"dtype {arr.dtype}, expected booleans"
        bad = arr != exp
    else:
        if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
            return f"dtype {arr.dtype}, expected numbers"
        a = arr.astype(np.float64)
        e = exp.astype(np.float64)
        bad = ~np.isclose(a, e, rtol=1e-5, atol=atol) | (np.isnan(a) != np.isnan(e))
    if np.any(bad):
        if exp.ndim == 0:
            return "wrong value"
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        return f"{int(np.sum(bad))} of {exp.size} entries differ; first at index {first}"
    return ""


def _failure(ex: Exercise, case: Case, why: str, expected: Any, got: Any) -> CheckResult:
    inputs = "\n".join(f"    {k} = {_show(v)}" for k, v in case.inputs.items())
    message = (
        f"✗ {ex.name}: case '{case.name}' failed: {why}\n"
        f"  inputs:\n{inputs}\n"
        f"  expected: {_show(expected)}\n"
        f"  got:      {_show(got)}\n"
        f"  hint: {ex.hint}"
    )
    return CheckResult(ex.name, "fail", case.name, message)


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
        why = _compare(expected, got, ex.atol)
        if why:
            return _failure(ex, case, why, expected, got)
    return CheckResult(
        ex.name, "pass", "", f"✓ {ex.name}: all {len(cases)} cases pass ({len(ex.fixed())} fixed, {ex.n_random} random)"
    )


def check(function: Callable[..., Any], exercise: str | None = None, seed: int = 0) -> None:
    """Check a student's function and print the outcome (see :func:`run_check`)."""
    print(run_check(function, exercise, seed).message)
