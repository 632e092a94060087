"""The one exception family the command line turns into a single line and exit code 2."""

from __future__ import annotations


class RbslError(Exception):
    """Bad input from a user: an unknown name, a malformed file, an invalid option.

    The CLI prints ``rbsl-lab: error: <message>`` and exits with code 2; library callers can
    catch it like any other exception. Subclasses also derive from the matching builtin
    (``ValueError``, ``FileNotFoundError``) so ordinary ``except`` clauses keep working.
    """


class InvalidOptionError(RbslError, ValueError):
    """An option (environment keyword, flag value) that is not one of the valid ones."""
