"""Notebook 10's exercise: fill a policy's observation vector from named sensor readings.

A separate entry (registered at the end of :mod:`rbsl_lab.exercises.registry`), so the
exercise can move with the grader without touching the others.
"""

from __future__ import annotations

import numpy as np

from rbsl_lab.exercises import references as ref
from rbsl_lab.exercises.registry import Case, Exercise, Inputs

_LAYOUT = ["grip_pos.x", "grip_pos.y", "grip_pos.z", "object_rot.roll", "object_rot.pitch", "object_rot.yaw", "gap"]


def _fill_fixed() -> list[Case]:
    # Readings are plain lists and floats: the grader hands them to the sandbox as JSON.
    grip = [0.1, -0.2, 0.3]
    return [
        Case("each axis goes where the layout names it", {"layout": _LAYOUT[:3], "readings": {"grip_pos": grip}}),
        Case(
            "the layout's order, not the readings' order",
            {"layout": ["grip_pos.z", "grip_pos.x", "grip_pos.y"], "readings": {"grip_pos": grip}},
        ),
        Case(
            "roll, pitch, yaw are components 0, 1, 2; a bare name is a scalar",
            {"layout": _LAYOUT, "readings": {"grip_pos": grip, "object_rot": [1.0, 2.0, 3.0], "gap": 0.04}},
        ),
        Case("a quantity not measured stays 0", {"layout": _LAYOUT, "readings": {"grip_pos": grip}}),
    ]


def _fill_random(rng: np.random.Generator) -> Inputs:
    names = [f"q{k}" for k in range(int(rng.integers(1, 5)))]
    layout = [f"{n}.{a}" for n in names for a in ("x", "y", "z")]
    order = rng.permutation(len(layout))
    readings = {n: rng.normal(size=3).tolist() for n in names if rng.uniform() < 0.8}
    return {"layout": [layout[i] for i in order], "readings": readings}


FILL_OBSERVATION = Exercise(
    "fill_observation",
    "10_sim_to_real",
    "fill_observation(layout, readings) -> float32 array (len(layout),)",
    "a policy's observation vector from named sensor readings, in the exported graph's layout",
    "Which component of a reading does each layout name point at, and in whose order do the "
    "entries come: the layout's or the readings'? What does the graph see for a quantity nobody measured?",
    ref.fill_observation,
    _fill_fixed,
    _fill_random,
)
