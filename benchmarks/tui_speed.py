"""How fast ``rbsl-lab tui`` starts and answers with 200 run directories on disk.

Writes 200 run directories (finished, cancelled, interrupted, failed; ~40 metric lines each) to
a temporary root, then measures, in one run of this script:

- **startup**: a fresh ``python`` process, from its spawn to the runs table holding all 200 rows
  (interpreter, imports, Textual, the first scan), headless at 120 x 40, median of 3;
- **key press**: in one app, the time a key takes from being sent to being handled and the
  screen refreshed (``pilot.press``, which also waits for the app to go idle): cursor moves,
  typing a filter, changing the sort, opening a run; wall time, and the process's CPU time
  (what the app itself computed, less dependent on a loaded machine); beside it the same cursor
  keys on a bare Textual DataTable of the same size, measured in the same run.

Targets (issue 12): startup under 2 s, a key press under 100 ms. Printed, never asserted.

    .venv/bin/python benchmarks/tui_speed.py
"""

from __future__ import annotations

import asyncio
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rbsl_lab.algos.config import resolve_config

N_RUNS = 200
STATES = ("done", "done", "done", "cancelled", "interrupted", "failed")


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


CHILD = """
import asyncio, sys, time
from pathlib import Path
from rbsl_lab.tui.app import RbslApp

async def main():
    app = RbslApp(Path(sys.argv[1]), refresh_interval=1.0, limit=2)
    async with app.run_test(size=(120, 40)) as pilot:
        while app.screen.query("#runs").first().row_count < int(sys.argv[2]):
            await asyncio.sleep(0.005)
        print("ready", flush=True)
asyncio.run(main())
"""


def startup_seconds(root: Path) -> float:
    """Wall time from spawning a Python process to the table holding every run."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(root), str(N_RUNS)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    elapsed = time.perf_counter() - t0
    proc.wait(timeout=60)
    assert line.strip() == "ready", line
    return elapsed


async def key_latencies(root: Path) -> dict[str, list[float]]:
    """Seconds per key press, by kind of key."""
    from textual.widgets import DataTable

    from rbsl_lab.tui.app import RbslApp

    app = RbslApp(root, refresh_interval=1.0, limit=2)
    kinds = ("cursor down/up", "filter typing", "sort (o)", "open and close a run")
    out: dict[str, list[float]] = {k: [] for k in kinds}
    cpu: dict[str, list[float]] = {k: [] for k in kinds}
    async with app.run_test(size=(120, 40)) as pilot:
        while app.screen.query_one("#runs", DataTable).row_count < N_RUNS:
            await asyncio.sleep(0.01)
        await app.workers.wait_for_complete()
        await pilot.pause(0.5)

        async def timed(kind: str, *keys: str) -> None:
            for key in keys:
                t, c = time.perf_counter(), time.process_time()
                await pilot.press(key)
                out[kind].append(time.perf_counter() - t)
                cpu[kind].append(time.process_time() - c)

        await timed("cursor down/up", *(["down"] * 40 + ["up"] * 20))
        await timed("sort (o)", *(["o"] * 12))
        await pilot.press("slash")
        await timed("filter typing", *"rbsl push", *(["backspace"] * 9))
        await pilot.press("enter")
        for _ in range(5):
            await timed("open and close a run", "enter", "escape")
    return {**out, **{f"{k} (CPU time)": v for k, v in cpu.items()}}


async def baseline_latencies() -> list[float]:
    """The same cursor keys on a bare Textual DataTable of 200 x 12 cells: what the machine gives any app."""
    from textual.app import App, ComposeResult
    from textual.widgets import DataTable

    class Bare(App[None]):
        def compose(self) -> ComposeResult:
            yield DataTable()

        def on_mount(self) -> None:
            table = self.query_one(DataTable)
            table.add_columns(*"abcdefghijkl")
            for i in range(N_RUNS):
                table.add_row(*[f"cell {i}"] * 12)

    out = []
    async with Bare().run_test(size=(120, 40)) as pilot:
        await pilot.pause(0.5)
        for key in ["down"] * 40 + ["up"] * 20:
            t = time.perf_counter()
            await pilot.press(key)
            out.append(time.perf_counter() - t)
    return out


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "runs"
        write_runs(root)
        os.sync()
        startups = [startup_seconds(root) for _ in range(3)]
        print(f"{N_RUNS} run directories; startup (process spawn to a full table, 120x40, headless):")
        print(f"  median {statistics.median(startups):.2f} s  (runs: {', '.join(f'{s:.2f}' for s in startups)})"
              f"  target < 2 s")  # fmt: skip
        lat = asyncio.run(key_latencies(root))
        base = statistics.median(asyncio.run(baseline_latencies()))
        print("key press, sent to handled and refreshed (ms):  median    max   presses  median / bare DataTable")
        for kind, values in lat.items():
            ms = [v * 1000 for v in values]
            med = statistics.median(ms)
            print(f"  {kind:<28} {med:>12.1f} {max(ms):>6.1f} {len(ms):>9}  {med / (base * 1000):>10.2f}")
        print(f"  {'bare DataTable, cursor':<28} {base * 1000:>12.1f}  (the same keys on a plain 200-row table)")
        print(f"  target < 100 ms per key; load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
