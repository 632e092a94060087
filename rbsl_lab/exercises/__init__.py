"""Classroom exercises that check themselves, and the instructor's export and grading.

In a notebook::

    from rbsl_lab.exercises import check
    def shaped_costs(c):
        ...
    check(shaped_costs)      # ✓ or which case failed, expected vs got, a hint

:mod:`registry` lists the exercises, :mod:`check` runs them (comparing with :mod:`compare`),
:mod:`notebooks` cuts solutions out of notebooks (nbgrader's ``### BEGIN SOLUTION`` /
``### END SOLUTION`` markers), :mod:`grading` grades filled-in notebooks, each student contained
by :mod:`sandbox` with :mod:`kernel` as the only code of ours inside (it returns data; the
verdict is made by the grader), and :mod:`reports` writes the table, JSON, CSV gradebook and
feedback files.
"""

from rbsl_lab.exercises.check import CheckResult, check, run_check
from rbsl_lab.exercises.registry import EXERCISES, Exercise, get_exercise, notebook_exercises

__all__ = ["EXERCISES", "CheckResult", "Exercise", "check", "get_exercise", "notebook_exercises", "run_check"]
