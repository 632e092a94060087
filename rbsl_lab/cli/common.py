"""Pieces every command group shares: the one-line-error parser, argument types, progress."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, NoReturn

EXIT_USAGE = 2


class Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (no usage dump) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE`` and exit with code 2."""
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number >= 1, got {value}")
    return value


def split_list(text: str) -> list[str]:
    """``"a, b,,c"`` -> ``["a", "b", "c"]``."""
    return [x.strip() for x in text.split(",") if x.strip()]


def task_list(text: str) -> list[str]:
    """Comma-separated task names (or ``all``), each resolved to its canonical name."""
    from rbsl_lab.envs import TASKS, get_task

    if text == "all":
        return list(TASKS)
    return [get_task(t).name for t in split_list(text)]


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``--set FIELD=VALUE`` items -> typed config overrides (unknown fields are an error)."""
    from dataclasses import fields

    from rbsl_lab.algos.config import TrainConfig
    from rbsl_lab.errors import InvalidOptionError

    types = {f.name: f.type for f in fields(TrainConfig)}
    out: dict[str, object] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or key not in types:
            valid = ", ".join(sorted(types))
            raise InvalidOptionError(f"--set {item!r}: expected FIELD=VALUE with a config field ({valid})")
        kind = str(types[key])
        try:
            if kind == "bool":
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                out[key] = text.lower() in ("true", "1")
            elif kind == "int":
                out[key] = int(text)
            elif kind == "float":
                out[key] = float(text)
            else:
                out[key] = text
        except ValueError:
            raise InvalidOptionError(f"--set {item!r}: {key} expects a {kind}") from None
    return out


if TYPE_CHECKING:
    # what ``Parser.add_subparsers(parser_class=Parser)`` returns; each command group's register() takes it
    Subparsers = argparse._SubParsersAction[Parser]


@contextmanager
def cycle_bar(total: int, desc: str) -> Iterator[Callable[[int, dict[str, float]], None]]:
    """A tqdm bar over training cycles; yields the ``on_cycle(cycle, metrics)`` callback to pass on."""
    from tqdm import tqdm

    with tqdm(total=total, desc=desc, unit="cycle", disable=None) as bar:

        def on_cycle(cycle: int, metrics: dict[str, float]) -> None:
            bar.n = cycle
            bar.refresh()

        yield on_cycle


def print_summary(summary: dict[str, Any]) -> None:
    """Print a finished run's final and best evaluations."""
    from rbsl_lab.evaluate import format_metrics

    final = summary["final"]
    best = summary["best"]
    assert isinstance(final, dict) and isinstance(best, dict)
    print(format_metrics("final", final))
    print(format_metrics(f"best (cycle {best['cycle']}, optimistic)", best["metrics"]))
