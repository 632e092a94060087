"""Filling a policy's observation vector from named sensor readings (numpy only).

A graph exported by ``rbsl-lab export`` names its observation entries in its metadata
(``Controller.observation_layout``), e.g. ``"grip_pos.x"``, ``"object_rot.yaw"``,
``"finger_left"``. A robot-side loop has readings by quantity (``{"grip_pos": (3,), ...}``);
:func:`fill_observation` puts each reading where the layout says, and leaves entries of
quantities it was not given at 0 (a camera that measures no rotation, say).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Component names after the dot, and the index each reads from a reading's vector.
AXES: dict[str, int] = {"x": 0, "y": 1, "z": 2, "roll": 0, "pitch": 1, "yaw": 2}


def fill_observation(layout: Sequence[str], readings: Mapping[str, Any]) -> NDArray[np.float32]:
    """The observation ``(len(layout),)`` float32 for named readings.

    Args:
        layout: Entry names in order, ``"<quantity>.<axis>"`` (axis x/y/z or roll/pitch/yaw)
            or a bare ``"<quantity>"`` for a scalar.
        readings: Quantity -> value: a vector ``(3,)`` for dotted names, a number for bare ones.
            Quantities the layout does not name are an error (a typo would silently leave an
            entry at 0); named quantities missing from ``readings`` stay 0.

    Returns:
        The observation vector.

    Raises:
        ValueError: for a reading the layout does not name.
    """
    quantities = {name.split(".")[0] for name in layout}
    unknown = sorted(set(readings) - quantities)
    if unknown:
        raise ValueError(f"readings not in the layout: {', '.join(unknown)}")
    out = np.zeros(len(layout), dtype=np.float32)
    for i, name in enumerate(layout):
        quantity, _, axis = name.partition(".")
        if quantity not in readings:
            continue
        value = readings[quantity]
        out[i] = float(np.asarray(value, dtype=np.float64).reshape(-1)[AXES[axis]]) if axis else float(value)
    return out
