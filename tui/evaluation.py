"""The run screen's ``e``: evaluate a run's checkpoints (at another limit), with progress and a history.

It evaluates as ``rbsl-lab eval`` does (the ``final`` and ``best`` checkpoints, the same
episodes, the same ``evals/eval_*.npz`` files), in a process of its own started by the run
screen::

    python -m rbsl_lab.tui.evaluation RUN_DIR --episodes N [--limit L] [--no-recovery]

Its standard output is JSON lines the app reads as they come: ``{"progress": {"checkpoint":
"final", "done": 8, "total": 20}}`` while it rolls out, then ``{"result": RECORD}``. Before that
last line the record is kept in ``RUN_DIR/evals/history/<UTC time>-<pid>.json`` (written
atomically: temp + rename), so each evaluation stays on disk and the run screen lists them all
(:func:`read_history`). Errors are one line on standard error and exit status 2.

Reading the history is pure Python (no torch); evaluating imports the library.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The history folder inside a run directory.
HISTORY_DIR = Path("evals") / "history"


@dataclass(frozen=True)
class HistoryEntry:
    """One kept evaluation (or why a file of the history does not read).

    Attributes:
        path: Its file.
        record: What the evaluation wrote (``None`` if the file does not read).
        error: Why it does not read.
    """

    path: Path
    record: dict[str, Any] | None
    error: str | None = None


def read_history(run_dir: Path) -> list[HistoryEntry]:
    """Every evaluation kept for ``run_dir``, oldest first (an unreadable file says why; never raises)."""
    folder = run_dir / HISTORY_DIR
    try:
        paths = sorted(p for p in folder.iterdir() if p.suffix == ".json" and not p.name.startswith("."))
    except OSError:
        return []
    out = []
    for p in paths:
        try:
            record = json.loads(p.read_text())
            if not isinstance(record, dict) or not all(isinstance(record.get(k), dict) for k in ("final", "best")):
                raise ValueError("not an evaluation record")
            out.append(HistoryEntry(p, record))
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            out.append(HistoryEntry(p, None, f"{p}: unreadable ({type(exc).__name__})"))
    return out


def label(record: dict[str, Any]) -> str:
    """``eval 20 ep, l=0.5, pi_g only`` for a record's settings."""
    text = f"eval {record.get('episodes')} ep"
    if record.get("limit_asked") is not None:
        text += f", l={record['limit_asked']:g}"
    return text + (", pi_g only" if record.get("no_recovery") else "")


def evaluate_run(
    run_dir: Path,
    episodes: int,
    limit: float | None,
    no_recovery: bool,
    on_progress: Callable[[str, int, int], None] | None = None,
) -> dict[str, Any]:
    """Evaluate the run's ``final`` and ``best`` checkpoints, keep the record, return it.

    Args:
        run_dir: The run directory.
        episodes: Episodes per checkpoint.
        limit: RbSL's switching limit l (violations per episode); ``None``: the run's own.
        no_recovery: Act with pi_g alone.
        on_progress: Called with ``(checkpoint, episodes done, episodes)`` as episodes finish.

    Returns:
        The record kept in the history: settings, when, ``limit`` (both units) and, per
        checkpoint, its cycle and metrics.

    Raises:
        RbslError: Not a run, no checkpoint, a limit for a run without one (one line each).
    """
    from rbsl_lab.algos.config import check_cost_limit
    from rbsl_lab.evaluate import evaluate
    from rbsl_lab.paths import atomic_write_bytes
    from rbsl_lab.train import load_agent, save_episodes

    if limit is not None:
        check_cost_limit(limit)
    loaded = [(which, *load_agent(run_dir, which, limit)) for which in ("latest", "best")]  # both, before any work
    started = time.time()
    record: dict[str, Any] = {
        "episodes": episodes, "limit_asked": limit, "no_recovery": no_recovery, "started": started,
    }  # fmt: skip
    for which, cfg, agent, cycle in loaded:
        name = "final" if which == "latest" else "best"
        record["limit"] = cfg.limit_record()
        done = 0

        def step(n: int, name: str = name) -> None:
            nonlocal done
            done += n
            if on_progress is not None:
                on_progress(name, done, episodes)

        if on_progress is not None:
            on_progress(name, 0, episodes)
        ev = evaluate(agent, cfg.task, episodes, cfg.gamma, use_recovery=not no_recovery, on_episodes=step)
        record[name] = {"checkpoint": which, "cycle": cycle, **ev.metrics}
        file = f"eval_{name}_{episodes}" + (f"_limit{limit:g}" if limit is not None else "")
        file += "_norecovery" if no_recovery else ""
        save_episodes(run_dir / "evals" / f"{file}.npz", ev)  # the names 'rbsl-lab eval' gives them
    record["ended"] = time.time()
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(started))
    atomic_write_bytes(
        run_dir / HISTORY_DIR / f"{stamp}-{os.getpid()}.json", (json.dumps(record, indent=1) + "\n").encode()
    )
    return record


def main(argv: Sequence[str] | None = None) -> int:
    """The process the run screen starts; JSON lines on stdout, one error line on stderr."""
    parser = argparse.ArgumentParser(prog="python -m rbsl_lab.tui.evaluation")
    parser.add_argument("run_dir")
    parser.add_argument("--episodes", type=int, required=True)
    parser.add_argument("--limit", type=float, default=None)
    parser.add_argument("--no-recovery", action="store_true")
    args = parser.parse_args(argv)

    def say(obj: dict[str, Any]) -> None:
        print(json.dumps(obj), flush=True)

    def progress(checkpoint: str, done: int, total: int) -> None:
        say({"progress": {"checkpoint": checkpoint, "done": done, "total": total}})

    from rbsl_lab.errors import RbslError

    try:
        if args.episodes < 1:
            raise RbslError(f"--episodes must be >= 1, got {args.episodes}")
        record = evaluate_run(Path(args.run_dir), args.episodes, args.limit, args.no_recovery, progress)
    except RbslError as exc:
        print(f"rbsl-lab: error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rbsl-lab: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rbsl-lab: interrupted", file=sys.stderr)
        return 130
    say({"result": record})
    return 0


if __name__ == "__main__":
    sys.exit(main())
