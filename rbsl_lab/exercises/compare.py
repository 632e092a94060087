"""Compare a returned value with the expected one: shape, dtype kind, then value.

Used by the students' self-check (:mod:`rbsl_lab.exercises.check`) and by the grader, always in
the process that holds the expected value (the grader's own, never the graded kernel's).
"""

from __future__ import annotations

from typing import Any

import numpy as np

_KIND = {"b": "booleans", "i": "integers", "u": "integers", "f": "floats"}


def compare(expected: Any, got: Any, atol: float) -> str:
    """Why ``got`` differs from ``expected`` (``""`` if it does not).

    The shapes must be equal (a scalar is shape ``()``); the dtype's kind must match the
    expected one: booleans for a mask, integers for an index, floats for a value (any width);
    values then agree within ``rtol=1e-5`` and ``atol``, NaN only where NaN is expected.

    Args:
        expected: The reference's value.
        got: The value to check.
        atol: Absolute tolerance of a float comparison.

    Returns:
        One line saying what differs, or ``""``.
    """
    exp = np.asarray(expected)
    try:
        arr = np.asarray(got)
    except Exception as exc:
        return f"the result could not be read as an array ({type(exc).__name__})"
    if arr.shape != exp.shape:
        return f"shape {arr.shape}, expected {exp.shape}"
    want = _KIND.get(exp.dtype.kind, "numbers")
    if arr.dtype.kind not in "biuf":
        return f"dtype {arr.dtype}, expected {want}"
    if _KIND[arr.dtype.kind] != want:
        return f"dtype {arr.dtype}, expected {want}"
    if exp.dtype.kind in "biu":
        bad = arr != exp
    else:
        a = arr.astype(np.float64)
        e = exp.astype(np.float64)
        bad = ~np.isclose(a, e, rtol=1e-5, atol=atol) | (np.isnan(a) != np.isnan(e))
    if np.any(bad):
        if exp.ndim == 0:
            return "wrong value"
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        return f"{int(np.sum(bad))} of {exp.size} entries differ; first at index {first}"
    return ""
