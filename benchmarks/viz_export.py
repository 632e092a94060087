"""How long a 50-step episode takes to export as standalone HTML, and how big the page is, per task.

Prints, for one expert episode of each task's shipped dataset: the replay (reset from the stored
seed, stored actions, every observation checked), the export (kinematics of 51 frames, meshcat
commands, page) and the page's size; then the same export from a run directory's stored
episode (no replay) when a run directory is given. Targets (not asserted): export <= 5 s,
HTML <= 10 MB.

    .venv/bin/python benchmarks/viz_export.py [RUN_DIR ...]
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rbsl_lab.data.catalog import shipped_datasets_dir
from rbsl_lab.envs import TASKS
from rbsl_lab.viz.animation import animate
from rbsl_lab.viz.episodes import Episode, dataset_episodes, run_episodes
from rbsl_lab.viz.export import page


def export_seconds(episodes: list[Episode]) -> tuple[float, int]:
    t0 = time.perf_counter()
    html = page(animate(episodes))
    return time.perf_counter() - t0, len(html.encode("utf-8"))


def cli_seconds(args: list[str]) -> float:
    """Wall time of ``rbsl-lab render ARGS --out TMP.html`` in a fresh process (imports included)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "rbsl_lab.cli", "render", *args, "--out", str(Path(tmp) / "x.html")]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        return time.perf_counter() - t0


def main() -> None:
    print("export: kinematics of 51 frames + meshcat commands + page, in one process (model cached after 1st)")
    print("CLI: the whole 'rbsl-lab render' command in a fresh process (imports, env build, replay, write)")
    head = f"{'source':<34}{'replay s':>10}{'export s (1st)':>16}{'export s (2nd)':>16}{'HTML MB':>10}{'CLI s':>8}"
    print(head)
    for task in TASKS:
        path = shipped_datasets_dir() / f"{task}_expert.npz"
        t0 = time.perf_counter()
        episodes = dataset_episodes(path, [0])
        replay = time.perf_counter() - t0
        first, size = export_seconds(episodes)  # the first export of a task builds its model and scene
        second, _ = export_seconds(episodes)
        cli = cli_seconds(["--dataset", str(path), "--episodes", "0"])
        row = f"{path.name + ' episode 0':<34}{replay:>10.2f}{first:>16.2f}{second:>16.2f}{size / 1e6:>10.2f}"
        print(f"{row}{cli:>8.2f}")
    from rbsl_lab.viz.frames import gif_bytes

    print("\nGIF (MuJoCo's renderer, 480 x 480, 51 frames)")
    print(f"{'source':<34}{'GIF s':>10}{'GIF MB':>10}")
    for task in TASKS:
        episodes = dataset_episodes(shipped_datasets_dir() / f"{task}_expert.npz", [0])
        t0 = time.perf_counter()
        data = gif_bytes(episodes)
        print(f"{task + '_expert.npz episode 0':<34}{time.perf_counter() - t0:>10.2f}{len(data) / 1e6:>10.2f}")
    if sys.argv[1:]:
        print()
    for run_dir in sys.argv[1:]:
        episodes = run_episodes(Path(run_dir), "final", [0])
        first, size = export_seconds(episodes)
        second, _ = export_seconds(episodes)
        cli = cli_seconds([run_dir, "--episodes", "0"])
        row = f"{Path(run_dir).name + ' (stored) episode 0':<34}{'-':>10}{first:>16.2f}{second:>16.2f}"
        print(f"{row}{size / 1e6:>10.2f}{cli:>8.2f}")


if __name__ == "__main__":
    main()
