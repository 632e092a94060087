"""Pieces every command group shares: the one-line-error parser, argument types, progress."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, NoReturn

EXIT_USAGE = 2


class Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line (no usage dump) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``rbsl-lab: error: SUBCOMMAND: MESSAGE`` (one line) and exit with code 2."""
        root, _, sub = self.prog.partition(" ")
        where = f"{sub}: " if sub else ""
        text = " ".join(message.split())
        self.exit(EXIT_USAGE, f"{root}: error: {where}{text}\n")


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


def seed_list(text: str) -> list[int]:
    """``--seeds``: comma-separated whole numbers, at least one."""
    from rbsl_lab.errors import InvalidOptionError

    try:
        seeds = [int(s) for s in split_list(text)]
    except ValueError:
        raise InvalidOptionError(f"--seeds expects comma-separated whole numbers, got {text!r}") from None
    if not seeds:
        raise InvalidOptionError("--seeds names no seed")
    return seeds


def task_list(text: str) -> list[str]:
    """Comma-separated task names (or ``all``), each resolved to its canonical name."""
    from rbsl_lab.envs import TASKS, get_task

    if text == "all":
        return list(TASKS)
    return [get_task(t).name for t in split_list(text)]


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``--set FIELD=VALUE`` items -> typed config overrides, each checked against its rule.

    Raises:
        InvalidOptionError: not ``FIELD=VALUE``, an unknown field, a field with its own option
            (``--algo``...), a field given twice, or a value outside the field's rule
            (:data:`rbsl_lab.algos.config_fields.FIELD_RULES`).
    """
    from rbsl_lab.algos.config_fields import FIELD_RULES, IDENTITY_FIELDS, parse_value
    from rbsl_lab.errors import InvalidOptionError

    out: dict[str, object] = {}
    for item in items:  # every name first, then the values
        key, sep, _ = item.partition("=")
        key = key.strip()
        if not sep or key not in FIELD_RULES:
            valid = ", ".join(sorted(k for k in FIELD_RULES if k not in IDENTITY_FIELDS))
            raise InvalidOptionError(f"--set {item!r}: expected FIELD=VALUE with a config field ({valid})")
        if key in IDENTITY_FIELDS:
            raise InvalidOptionError(f"--set {item!r}: {key} has its own option, --{key}")
    for item in items:
        key, _, text = item.partition("=")
        key = key.strip()
        if key in out:
            raise InvalidOptionError(f"--set {item!r}: {key} is set twice")
        try:
            out[key] = parse_value(key, text)
        except InvalidOptionError as exc:
            raise InvalidOptionError(f"--set {item!r}: {exc}") from None
    return out


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: a whole number in ``[low, high]`` (``1e3`` and ``1.5`` are refused)."""

    def parse(text: str) -> int:
        try:
            value = int(text.strip().replace("_", ""))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a whole number from {low:,} to {high:,}, got {value:,}")
        return value

    parse.__name__ = "whole number"  # argparse names the type in its messages
    return parse


#: ``--seed``: what numpy, torch and the environments all accept.
seed_int = bounded_int(0, 2**32 - 1)
#: Episode counts of tours and evaluations.
episodes_int = bounded_int(1, 100_000)


if TYPE_CHECKING:
    # what ``Parser.add_subparsers(parser_class=Parser)`` returns; each command group's register() takes it
    Subparsers = argparse._SubParsersAction[Parser]


def _clock(seconds: float) -> str:
    seconds = max(0, round(seconds))
    h, rest = divmod(seconds, 3600)
    return f"{h}:{rest // 60:02d}:{rest % 60:02d}" if h else f"{rest // 60}:{rest % 60:02d}"


class PlainProgress:
    """Progress as plain lines (for a log, where a tqdm bar prints nothing): one every ``every`` seconds.

    Each line says what runs, how far it is and about how long is left, e.g.
    ``rbsl-lab: tour: 24/160 ep (15%), 0:42 elapsed, about 3:58 left``; a first line when the
    work starts and a last one when it is complete.

    Args:
        total: Units of work.
        desc: What runs.
        unit: The unit's name.
        every: Seconds between lines.
        stream: Where the lines go (default: stderr).
        clock: Seconds, monotonic (for tests).
    """

    def __init__(
        self,
        total: int,
        desc: str,
        unit: str,
        every: float = 10.0,
        stream: Any = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total, self.desc, self.unit, self.every = total, desc, unit, every
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.n = 0
        self.start = self.clock()
        self.last = self.start
        self._line(f"started, {total:,} {unit} to go")

    def _line(self, text: str) -> None:
        print(f"rbsl-lab: {self.desc}: {text}", file=self.stream, flush=True)

    def set(self, n: int) -> None:
        """The work done so far is ``n`` units; a line if ``every`` seconds passed or the work is complete."""
        self.n = min(n, self.total)
        now = self.clock()
        if self.n >= self.total or now - self.last >= self.every:
            self.last = now
            elapsed = now - self.start
            share = self.n / self.total if self.total else 1.0
            if self.n >= self.total:
                self._line(f"{self.n:,}/{self.total:,} {self.unit} (100%), done in {_clock(elapsed)}")
                return
            left = f"about {_clock(elapsed * (1 - share) / share)} left" if self.n else "time left not known yet"
            self._line(f"{self.n:,}/{self.total:,} {self.unit} ({100 * share:.0f}%), {_clock(elapsed)} elapsed, {left}")

    def update(self, n: int = 1) -> None:
        """``n`` more units done."""
        self.set(self.n + n)


@contextmanager
def progress(total: int, desc: str, unit: str, plain_every: float = 10.0) -> Iterator[Callable[..., None]]:
    """A tqdm bar on a terminal, else :class:`PlainProgress` lines; yields ``update(n=1)``."""
    if sys.stderr.isatty():
        from tqdm import tqdm

        with tqdm(total=total, desc=desc, unit=unit) as bar:
            yield bar.update
    else:
        yield PlainProgress(total, desc, unit, plain_every).update


@contextmanager
def cycle_bar(
    total: int, desc: str, plain_every: float | None = None
) -> Iterator[Callable[[int, dict[str, float]], None]]:
    """A tqdm bar over training cycles; yields the ``on_cycle(cycle, metrics)`` callback to pass on.

    With ``plain_every`` and stderr not a terminal (a log), plain :class:`PlainProgress` lines
    instead (tqdm prints nothing there).
    """
    if plain_every is not None and not sys.stderr.isatty():
        plain = PlainProgress(total, desc, "cycles", plain_every)
        yield lambda cycle, metrics: plain.set(cycle)
        return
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
