"""How fast ``rbsl-lab tui`` starts and answers with 200 run directories on disk, in a real terminal.

Writes 200 run directories (finished, cancelled, interrupted, failed; ~40 metric lines each) to
a temporary root, then runs ``python -m rbsl_lab.cli tui`` in a pseudo-terminal of 120 x 40 (the
real Linux driver, as a user runs it; no Pilot, no headless mode) and measures:

- **startup**: from spawning the process to the terminal receiving the counts line
  ``200 runs: ...`` (painted in the same frame as the full table), median of 3;
- **first views**: in a fresh app each time (median of 3), ``f1`` pressed as soon as the table
  shows, to the help's keys painted; then ``enter`` to the run screen and ``3`` to its log;
- **key press**: from writing the key's bytes to the terminal until the terminal has received
  every piece of screen text the key changes (the *frame carrying the change*, e.g. for a cursor
  move both the newly highlighted row and the info line naming its run; for a filter letter the
  input's text and, when the set of shown runs changes, the new counts line), for cursor moves,
  typing a filter, changing the sort, opening a run (its title, then its evaluations once the
  worker has read them; six different runs, one row apart, since the app reuses one run screen)
  and closing it (escape and backspace, in turn). Beside each, the CPU time of the app's UI
  thread from the key to the terminal going quiet (``/proc/<pid>/task/<pid>/schedstat``: what
  the app computed, less dependent on a loaded machine); beside them a bare Textual DataTable of
  200 x 12 cells measured the same way: cursor keys, a sort, a clear and refill with 40 or 200
  rows, and escape (the floors any Textual app has here for a cursor move, a re-sort, a filter
  that changes the rows and the escape key).

Escape has a floor of its own: a lone ESC byte may start an escape sequence, so Textual's input
thread reports it only once ``ESCDELAY`` (100 ms) passed with nothing after it, checked when its
0.1 s ``select`` wakes; terminals with the kitty keyboard protocol send an unambiguous escape.
The run screen also closes on backspace, which has no such wait.

What is not included: the terminal emulator's own drawing of the bytes. Keys are sent 50-150 ms
apart, so some land while the app's once-a-second rescan runs (as they would for a user).
Pilot's ``press`` is not used as a clock: it waits for idleness in 20 ms sleeps (at least two per
key), so it gave 63 ms per cursor key on the bare DataTable that this script times at ~9 ms.

Targets (issue 12): startup under 2 s, a key press under 100 ms. Printed, never asserted.

    .venv/bin/python benchmarks/tui_speed.py
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import select
import signal
import statistics
import struct
import sys
import tempfile
import termios
import time
from dataclasses import dataclass, field
from pathlib import Path

from rbsl_lab.algos.config import resolve_config

N_RUNS = 200
STATES = ("done", "done", "done", "cancelled", "interrupted", "failed")
SIZE = (120, 40)  # columns, lines
KEYS = {"down": b"\x1b[B", "up": b"\x1b[A", "enter": b"\r", "escape": b"\x1b", "backspace": b"\x7f"}


def write_runs(root: Path, n: int = N_RUNS) -> None:
    """``n`` run directories with configs, metrics, state files and (when done) summaries."""
    algos, tasks, mixes = ("gcsl", "wgcsl", "gofar", "amlag", "rbsl"), ("reach", "push"), ("0.1-0.9", "0.5-0.5")
    t0 = time.time() - 3600
    for i in range(n):
        algo, task, mix, seed = algos[i % 5], tasks[i // 5 % 2], mixes[i // 10 % 2], i // 20
        cfg = resolve_config(algo, task, mix, seed, "tiny")
        run = root / f"{algo}_{cfg.task}_{mix}_s{seed}"
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps(cfg.to_dict(), indent=2))
        state = STATES[i % len(STATES)]
        lines = []
        for c in range(10, 151, 10):
            lines.append({"kind": "train", "cycle": c, "updates": c * 50, "loss/actor": 1.0 / c, "q/goal": 0.5})
            if c % 50 == 0 and c < 150:
                lines.append({"kind": "eval", "cycle": c, "updates": c * 50, "eval/success": c / 200,
                              "eval/cost_return": 10 - c / 20, "eval/goal_progress": 0.5})  # fmt: skip
        final = {"eval/success": 0.8, "eval/cost_return": 3.0, "eval/recovery_frac": 0.02}
        if state == "done":
            lines.append({"kind": "final", "cycle": 150, "updates": 7500, **final})
        (run / "metrics.jsonl").write_text("".join(json.dumps(m) + "\n" for m in lines))
        status = {"state": "running" if state == "interrupted" else state, "pid": 999_999_999, "pid_start": 1,
                  "host": "bench", "command": "train", "started": t0, "heartbeat": t0 + 80, "cycle": 150,
                  "cycles": 150, "elapsed_before": 0.0, "ended": t0 + 80, "error": None}  # fmt: skip
        (run / "status.json").write_text(json.dumps(status))
        if state == "done":
            summary = {"algo": algo, "task": cfg.task, "mix": mix, "seed": seed, "preset": "tiny", "variant": "paper",
                       "final": final, "best": {"cycle": 100, "metrics": final}}  # fmt: skip
            (run / "summary.json").write_text(json.dumps(summary))


@dataclass
class Terminal:
    """A process in a pseudo-terminal: write keys, wait for the screen text they should bring."""

    argv: list[str]
    pid: int = 0
    fd: int = -1
    spawned: float = 0.0
    log: bytearray = field(default_factory=bytearray)

    def __post_init__(self) -> None:
        self.spawned = time.perf_counter()
        self.pid, self.fd = pty.fork()
        if self.pid == 0:  # the child: the app, on the pty's other end
            os.environ["TERM"] = "xterm-256color"
            os.execv(self.argv[0], self.argv)
        fcntl.ioctl(self.fd, termios.TIOCSWINSZ, struct.pack("HHHH", SIZE[1], SIZE[0], 0, 0))

    def _read(self, timeout: float) -> bytes:
        if not select.select([self.fd], [], [], max(0.0, timeout))[0]:
            return b""
        try:
            return os.read(self.fd, 1 << 16)
        except OSError as exc:  # the app exited
            raise RuntimeError(f"{self.argv}: the app exited; last output {bytes(self.log[-2000:])!r}") from exc

    def wait_for(self, needles: list[bytes], since: float, timeout: float = 20.0) -> list[float]:
        """Seconds from ``since`` until each needle had arrived (in the output read from then on)."""
        seen = bytearray()
        arrived: dict[bytes, float] = {}
        deadline = time.perf_counter() + timeout
        while True:
            now = time.perf_counter()
            arrived.update({n: now - since for n in needles if n not in arrived and n in seen})
            if len(arrived) == len(set(needles)):
                return [arrived[n] for n in needles]
            if now > deadline:
                raise TimeoutError(f"{needles} not painted; got {bytes(seen[-1500:])!r}")
            chunk = self._read(deadline - now)
            seen += chunk
            self.log += chunk

    def drain(self, quiet: float = 0.05, limit: float = 1.0) -> None:
        """Read until nothing arrives for ``quiet`` seconds (at most ``limit``)."""
        end = time.perf_counter() + limit
        while time.perf_counter() < end and (chunk := self._read(quiet)):
            self.log += chunk

    def ui_cpu(self) -> float:
        """CPU seconds of the app's main (UI) thread so far."""
        with open(f"/proc/{self.pid}/task/{self.pid}/schedstat") as f:
            return int(f.read().split()[0]) / 1e9

    def press(self, key: str, needles: list[bytes]) -> tuple[list[float], float]:
        """Write a key; (seconds until each needle is painted, UI-thread CPU seconds until quiet)."""
        self.drain(0.0, 0.0)
        cpu = self.ui_cpu()
        t = time.perf_counter()
        os.write(self.fd, KEYS.get(key, key.encode()))
        latencies = self.wait_for(needles, t)
        self.drain()
        return latencies, self.ui_cpu() - cpu

    def close(self) -> None:
        """Quit with ctrl+q (nothing runs, so no dialog), then make sure the process is gone."""
        os.write(self.fd, b"\x11")
        try:
            self.drain(0.2, 3.0)
        except RuntimeError:
            pass
        try:
            os.kill(self.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        os.waitpid(self.pid, 0)
        os.close(self.fd)


def app_argv(root: Path) -> list[str]:
    return [sys.executable, "-m", "rbsl_lab.cli", "tui", "--root", str(root), "--workers", "2"]


BARE = """
from textual.app import App, ComposeResult
from textual.widgets import DataTable, Static

class Bare(App[None]):
    BINDINGS = [("o", "sort"), ("f", "filter"), ("escape", "escape")]
    CSS = "DataTable { height: 1fr; } #line { height: 1; }"
    ops = 0

    def compose(self) -> ComposeResult:
        yield DataTable(cursor_type="row")
        yield Static(id="line")

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        for name in "abcdefghijkl":
            table.add_column(name, key=name)
        self.fill(200)
        self.query_one("#line", Static).update("bare ready")

    def fill(self, n: int) -> None:
        table = self.query_one(DataTable)
        table.clear()
        for i in range(n):
            table.add_row(f"r{i:03d}", *[f"cell {(i * 37) % 200}"] * 11, key=str(i))

    def done(self, what: str) -> None:
        self.ops += 1
        self.query_one("#line", Static).update(f"{what} {self.ops}", layout=False)

    def action_sort(self) -> None:
        self.query_one(DataTable).sort("abcdefghijkl"[self.ops % 2 + 1], reverse=self.ops % 4 > 1)
        self.done("sorted")

    def action_filter(self) -> None:
        self.fill(40 if self.ops % 2 == 0 else 200)
        self.done("filled")

    def action_escape(self) -> None:
        self.done("escaped")

Bare().run()
"""


def startup_seconds(root: Path) -> float:
    """Wall time from spawning ``rbsl-lab tui`` to the terminal showing the full table."""
    term = Terminal(app_argv(root))
    try:
        return term.wait_for([f"{N_RUNS} runs: ".encode()], term.spawned, timeout=60)[0]
    finally:
        term.close()


def first_views(root: Path) -> tuple[float, float, float]:
    """A fresh app's first help and first log view, each key pressed as soon as the table shows.

    Returns:
        Seconds from ``f1`` to the help's keys painted (the warm-up import may still run then),
        from ``enter`` to the run's title, and from ``3`` (pressed once the title shows) to its
        log painted.
    """
    term = Terminal(app_argv(root))
    try:
        term.wait_for([f"{N_RUNS} runs: ".encode()], term.spawned, timeout=60)
        (help_s,), _ = term.press("\x1bOP", [b"cancel (asks first"])  # f1
        term.press("escape", [f"{N_RUNS} runs: ".encode()])
        (open_s,), _ = term.press("enter", [b"Curves (1)"])
        (log_s,), _ = term.press("3", [b"no process log"])
        return help_s, open_s, log_s
    finally:
        term.close()


def cell(text: str) -> bytes:
    """A table cell's text as painted (padded by a space each side)."""
    return f" {text} ".encode()


def key_latencies(root: Path) -> dict[str, list[tuple[float, float]]]:
    """(latency, UI CPU) per key press, by kind of key, in one app."""
    from rbsl_lab.tui.model import SORT_KEYS, RunScanner, filter_rows
    from rbsl_lab.tui.screens.runs import COLUMNS, columns_for

    rows = RunScanner(root).scan()
    out: dict[str, list[tuple[float, float]]] = {}
    term = Terminal(app_argv(root))
    gaps = iter([0.05 + 0.1 * ((i * 7) % 11) / 10 for i in range(10_000)])

    def press(kind: str, key: str, needles: list[bytes]) -> list[float]:
        time.sleep(next(gaps))
        latencies, cpu = term.press(key, needles)
        out.setdefault(kind, []).append((max(latencies), cpu))
        return latencies

    try:
        term.wait_for([f"{N_RUNS} runs: ".encode()], term.spawned, timeout=60)
        time.sleep(2.0)  # the warm-up import of the config rules is done
        term.drain()
        shown = sorted(rows, key=SORT_KEYS["id"])
        cursor = 0
        for key in ["down"] * 40 + ["up"] * 20:
            cursor += 1 if key == "down" else -1
            row = shown[cursor]
            press("cursor down/up", key, [cell(row.key), str(row.path).encode()])
        for i in range(6):
            if i:  # the next run down: another run in the one run screen
                cursor += 1
                row = shown[cursor]
                press("cursor down/up", "down", [cell(row.key), str(row.path).encode()])
            title = f"   {row.algo} · {row.task} · {row.mix} · seed {row.seed}".encode()
            time.sleep(next(gaps))
            (head, evals), cpu = term.press("enter", [title, cell("2500")])
            out.setdefault("open a run: its title", []).append((head, cpu))
            out.setdefault("open a run: its evaluations", []).append((evals, cpu))
            back = ("escape", "backspace")[i % 2]  # both close it; backspace skips ESC's wait
            press(f"close it ({back})", back, [f"{N_RUNS} runs: ".encode()])
        columns = columns_for(SIZE[0])
        for i in range(1, 13):
            name = columns[i % len(columns)]
            press("sort (o)", "o", [f"{COLUMNS[name]} ▲".encode()])
        # the focused input's cursor on the placeholder's "/": typed letters go to it from now on
        # (a stall right after "/" let "r" reach the table before the focus had moved, as resume)
        term.press("/", [b"m/\x1b["])
        term.drain(0.3, 2.0)
        typed, last_count = "", len(rows)
        for key in [*"rbsl push", *(["backspace"] * 9)]:
            typed = typed[:-1] if key == "backspace" else typed + key
            # the input's text (an empty input shows its placeholder, the cursor on its first cell)
            needles = [b"m" + typed.encode() + b"\x1b["] if typed else [b" filter by words"]
            count = len(filter_rows(rows, text=typed))
            if count != last_count:
                needles.append(f"{N_RUNS} runs ({count} shown)".encode() if count != len(rows) else b"200 runs: ")
                last_count = count
            press("filter typing", key, needles)
    finally:
        term.close()
    return out


def bare_latencies() -> dict[str, list[tuple[float, float]]]:
    """A bare Textual DataTable of 200 x 12 cells, in a terminal: the floor of what the app does.

    Cursor keys (the highlighted row repainted), a sort of all rows (every visible cell
    re-rendered), a filter's work (clearing the table and adding 40 or 200 rows back), and the
    escape key repainting one line (its floor: Textual's wait for what may follow an ESC byte).
    """
    term = Terminal([sys.executable, "-c", BARE])
    out: dict[str, list[tuple[float, float]]] = {}
    gaps = iter([0.05 + 0.1 * ((i * 7) % 11) / 10 for i in range(10_000)])

    def press(kind: str, key: str, needles: list[bytes]) -> None:
        time.sleep(next(gaps))
        latencies, cpu = term.press(key, needles)
        out.setdefault(kind, []).append((max(latencies), cpu))

    try:
        term.wait_for([b"bare ready"], term.spawned, timeout=60)
        time.sleep(1.0)
        term.drain()
        cursor = 0
        for key in ["down"] * 40 + ["up"] * 20:
            cursor += 1 if key == "down" else -1
            press("bare DataTable: cursor", key, [cell(f"r{cursor:03d}")])
        ops = 0
        for _ in range(12):
            ops += 1
            press("bare DataTable: sort", "o", [f"sorted {ops}".encode()])
        for _ in range(12):
            ops += 1
            press("bare DataTable: clear, add 40/200", "f", [f"filled {ops}".encode()])
        for _ in range(12):
            ops += 1
            press("bare App: escape", "escape", [f"escaped {ops}".encode()])
    finally:
        term.close()
    return out


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the start")
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "runs"
        write_runs(root)
        os.sync()
        startups = [startup_seconds(root) for _ in range(3)]
        print(f"{N_RUNS} run directories, a {SIZE[0]}x{SIZE[1]} pseudo-terminal, the real driver:")
        print(f"startup, process spawn to the full table painted: median {statistics.median(startups):.2f} s"
              f"  (runs: {', '.join(f'{s:.2f}' for s in startups)})  target < 2 s")  # fmt: skip
        views = [first_views(root) for _ in range(3)]
        for i, name in enumerate(("first help (f1 at once)", "first run opened (enter)", "first log view (3)")):
            seconds = [v[i] for v in views]
            runs = ", ".join(f"{v:.2f}" for v in seconds)
            print(f"{name}: median {statistics.median(seconds):.2f} s  (runs: {runs})")
        lat = key_latencies(root)
        bare = bare_latencies()
    bare_ms = statistics.median(v[0] for v in bare["bare DataTable: cursor"]) * 1000
    print("key press, key bytes written to its change painted (ms):")
    print(f"  {'':<34} {'median':>7} {'p90':>7} {'max':>7} {'n':>4}  {'UI CPU':>7}  {'/ bare cursor':>6}")

    def line(name: str, values: list[tuple[float, float]]) -> None:
        ms = sorted(v[0] * 1000 for v in values)
        cpu = statistics.median(v[1] for v in values) * 1000
        p90 = ms[min(len(ms) - 1, round(0.9 * (len(ms) - 1)))]
        med = statistics.median(ms)
        print(f"  {name:<34} {med:>7.1f} {p90:>7.1f} {ms[-1]:>7.1f} {len(ms):>4}  {cpu:>7.1f}  {med / bare_ms:>6.2f}")

    for kind, values in lat.items():
        line(kind, values)
    for kind, values in bare.items():
        line(kind, values)
    print("  UI CPU: median CPU ms of the app's UI thread from the key to the terminal going quiet;")
    print("  'open a run: its evaluations': enter to the evaluations table filled by the load worker.")
    print(f"  target < 100 ms per key; load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
