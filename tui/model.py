"""What the app knows about the runs under its root, read from their directories alone.

Pure Python (no Textual, no torch), so it is quick to import and to test: :class:`RunScanner`
finds every run directory under a root, reads its state (``rbsl_lab.run_state``), config,
latest evaluation and elapsed time, and caches what it parsed by file size and modification
time, so a refresh of hundreds of runs reads only what changed.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rbsl_lab.run_state import STATUS_FILE, RunState, read_state

#: Where runs go unless ``--root`` says otherwise (relative to the working directory).
DEFAULT_ROOT = Path("runs")
#: The app's own folder under the root (logs of the processes it started); never a run.
APP_DIR = ".rbsl-tui"
#: Folders below a run directory that never hold runs.
_RUN_SUBDIRS = frozenset({"checkpoints", "evals", "renders"})
_MAX_DEPTH = 4


@dataclass(frozen=True)
class RunRow:
    """One run as the runs screen shows it.

    Attributes:
        key: The run directory relative to the root (unique, stable across refreshes).
        path: The run directory.
        algo: Algorithm (``?`` when unreadable).
        task: Task.
        mix: Mixture.
        seed: Seed (-1 when unknown).
        preset: Preset.
        variant: Variant.
        state: ``queued``, ``running``, ``done``, ``failed``, ``cancelled``, ``interrupted`` or ``unreadable``.
        cycle: Last cycle reported.
        cycles: Total cycles.
        success: Latest evaluation's success rate (``None`` before the first).
        cost: Latest evaluation's cost return.
        eval_label: Which evaluation those are (``final``, ``cycle 50``, ``-``).
        elapsed: Seconds spent training (all sessions), ``None`` if unknown.
        error: The error line of a failed or unreadable run.
        cost_limit: The run's constraint limit l (violations per episode), if known.
        starting: The app started its process and the run has not claimed its directory yet.
        started: When the run's current (or last) session started (seconds since the epoch).
    """

    key: str
    path: Path
    algo: str
    task: str
    mix: str
    seed: int
    preset: str
    variant: str
    state: str
    cycle: int = 0
    cycles: int = 0
    success: float | None = None
    cost: float | None = None
    eval_label: str = "-"
    elapsed: float | None = None
    error: str | None = None
    cost_limit: float | None = None
    starting: bool = False
    started: float | None = None

    @property
    def progress(self) -> float:
        """Share of the cycles done, in [0, 1]."""
        if self.state == "done":
            return 1.0
        return min(1.0, self.cycle / self.cycles) if self.cycles else 0.0

    def haystack(self) -> str:
        """The text that the free-text filter searches."""
        return " ".join(
            str(x) for x in (self.key, self.algo, self.task, self.mix, self.seed, self.preset, self.variant, self.state)
        ).lower()


def _unreadable(key: str, path: Path, error: str) -> RunRow:
    return RunRow(key, path, "?", "?", "?", -1, "?", "?", "unreadable", error=error)


def _sig(path: Path) -> tuple[int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_size, st.st_mtime_ns)


def latest_evaluation(path: Path, tail_bytes: int = 65536) -> dict[str, Any] | None:
    """The last ``eval`` or ``final`` line of a ``metrics.jsonl`` (read from its end).

    Raises:
        ValueError: A line in the part read does not parse.
    """
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            while True:
                f.seek(max(0, size - tail_bytes))
                chunk = f.read().decode()
                lines = chunk.splitlines()
                if size > tail_bytes:
                    lines = lines[1:]  # the first one may be cut
                for line in reversed(lines):
                    if line.strip():
                        record = json.loads(line)
                        if record.get("kind") in ("eval", "final"):
                            return dict(record)
                if tail_bytes >= size:
                    return None
                tail_bytes *= 8
    except FileNotFoundError:
        return None


def format_elapsed(seconds: float | None) -> str:
    """``75.3`` -> ``1m15s``; ``None`` -> ``-``."""
    if seconds is None:
        return "-"
    s = int(seconds)
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


class RunScanner:
    """Finds and reads the run directories under ``root``, re-reading only files that changed."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._config: dict[Path, tuple[tuple[int, int] | None, dict[str, Any] | str]] = {}
        self._metrics: dict[Path, tuple[tuple[int, int] | None, dict[str, Any] | str | None]] = {}
        self._summary: dict[Path, tuple[tuple[int, int] | None, dict[str, Any] | str | None]] = {}

    def run_dirs(self) -> list[Path]:
        """Every run directory under the root (a folder with a ``config.json`` or ``status.json``)."""
        found: list[Path] = []

        def walk(folder: Path, depth: int) -> None:
            try:
                entries = sorted(os.scandir(folder), key=lambda e: e.name)
            except OSError:
                return
            names = {e.name for e in entries}
            if depth > 0 and ("config.json" in names or STATUS_FILE in names):
                found.append(folder)
                return
            if depth >= _MAX_DEPTH:
                return
            for e in entries:
                if e.name.startswith(".") or e.name in _RUN_SUBDIRS:
                    continue
                try:
                    if e.is_dir():
                        walk(Path(e.path), depth + 1)
                except OSError:
                    continue

        walk(self.root, 0)
        return found

    def _cached_json(self, cache: dict[Path, Any], path: Path, reader: Any = None) -> dict[str, Any] | str | None:
        sig = _sig(path)
        hit = cache.get(path)
        if hit is not None and hit[0] == sig:
            return hit[1]  # type: ignore[no-any-return]
        value: dict[str, Any] | str | None
        if sig is None:
            value = None
        else:
            try:
                value = reader(path) if reader else json.loads(path.read_text())
                if value is not None and not isinstance(value, dict):
                    value = f"{path.name}: not a JSON object"
            except (OSError, ValueError, UnicodeDecodeError) as exc:
                value = f"{path}: unreadable ({type(exc).__name__})"
        cache[path] = (sig, value)
        return value

    def read(self, run_dir: Path, now: float | None = None) -> RunRow:
        """One run directory as a :class:`RunRow` (never raises: a broken one is ``unreadable``)."""
        now = time.time() if now is None else now
        key = str(run_dir.relative_to(self.root)) if run_dir.is_relative_to(self.root) else str(run_dir)
        st: RunState = read_state(run_dir, now)
        cfg = self._cached_json(self._config, run_dir / "config.json")
        base: dict[str, Any] = {"key": key, "path": run_dir}
        if isinstance(cfg, str) or (cfg is None and st.state != "running"):
            return _unreadable(key, run_dir, cfg if isinstance(cfg, str) else st.error or f"{run_dir}: no config.json")
        cfg = cfg or {}
        summary = self._cached_json(self._summary, run_dir / "summary.json")
        metrics = self._cached_json(self._metrics, run_dir / "metrics.jsonl", latest_evaluation)
        state: str = st.state
        error: str | None = st.error
        if st.state == "unreadable" or isinstance(summary, str) or isinstance(metrics, str):
            state = "unreadable"
            error = next(x for x in (st.error, summary, metrics) if isinstance(x, str))
        success = cost = None
        label = "-"
        if isinstance(summary, dict) and isinstance(summary.get("final"), dict):
            success, cost, label = (
                summary["final"].get("eval/success"),
                summary["final"].get("eval/cost_return"),
                "final",
            )
        elif isinstance(metrics, dict):
            success, cost = metrics.get("eval/success"), metrics.get("eval/cost_return")
            label = "final" if metrics.get("kind") == "final" else f"cycle {metrics.get('cycle')}"
        elapsed: float | None = st.elapsed if st.record else None
        if elapsed is None and isinstance(summary, dict):
            elapsed = summary.get("wall_seconds_last_session")
        cycles = st.cycles or int(cfg.get("cycles") or 0)
        cycle = st.cycle if st.record else (cycles if state == "done" else 0)
        return RunRow(
            **base,
            algo=str(cfg.get("algo", "?")),
            task=str(cfg.get("task", "?")),
            mix=str(cfg.get("mix", "?")),
            seed=int(cfg.get("seed", -1)),
            preset=str(cfg.get("preset", "?")),
            variant=str(cfg.get("variant", "?")),
            state=state,
            cycle=cycle,
            cycles=cycles,
            success=success,
            cost=cost,
            eval_label=label,
            elapsed=elapsed,
            error=error,
            cost_limit=cfg.get("cost_limit"),
            started=st.started,
        )

    def scan(self) -> list[RunRow]:
        """Every run under the root, in directory order."""
        now = time.time()
        rows = []
        for d in self.run_dirs():
            try:
                rows.append(self.read(d, now))
            except Exception as exc:  # the app must never crash on a run directory
                rows.append(_unreadable(str(d), d, f"{d}: {type(exc).__name__}: {exc}"))
        return rows


#: Columns a row can be sorted by, in the table's order: name -> key function.
SORT_KEYS: dict[str, Any] = {
    "id": lambda r: r.key,
    "algo": lambda r: r.algo,
    "task": lambda r: r.task,
    "mix": lambda r: r.mix,
    "seed": lambda r: r.seed,
    "preset": lambda r: r.preset,
    "variant": lambda r: r.variant,
    "status": lambda r: r.state,
    "progress": lambda r: r.progress,
    "success": lambda r: -1.0 if r.success is None else r.success,
    "cost": lambda r: float("inf") if r.cost is None else r.cost,
    "elapsed": lambda r: r.elapsed or 0.0,
}


def filter_rows(rows: list[RunRow], task: str = "", algo: str = "", state: str = "", text: str = "") -> list[RunRow]:
    """The rows matching every given filter (an empty one matches all); ``text``: every word."""
    words = text.lower().split()
    return [
        r
        for r in rows
        if (not task or r.task == task)
        and (not algo or r.algo == algo)
        and (not state or r.state == state)
        and all(w in r.haystack() for w in words)
    ]
