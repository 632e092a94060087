"""Run directories written by hand for the app's tests: every state, fixed numbers, fixed times."""

from __future__ import annotations

import json
import shutil
import socket
from pathlib import Path
from typing import Any

from rbsl_lab.algos.config import resolve_config

T0 = 1_765_800_000.0


def eval_metrics(success: float, cost: float, progress: float = 0.5, recovery: float = 0.0) -> dict[str, float]:
    return {
        "eval/success": success,
        "eval/discounted_return": success * 10,
        "eval/cost_return": cost,
        "eval/violation_share": min(1.0, cost / 10),
        "eval/goal_progress": progress,
        "eval/recovery_frac": recovery,
        "eval/q_c_mean": 0.1,
        "eval/episodes": 4.0,
    }


def make_run(
    root: Path,
    algo: str,
    seed: int,
    state: str = "done",
    *,
    task: str = "reach",
    mix: str = "0.1-0.9",
    curve: tuple[tuple[float, float], ...] = ((0.2, 9.0), (0.5, 6.0), (0.7, 4.0)),
    cycle: int | None = None,
    pid: int | None = None,
    pid_start: int | None = None,
    error: str | None = None,
    name: str | None = None,
) -> Path:
    """A smoke-sized run directory in ``state`` whose evaluations follow ``curve`` (success, cost)."""
    cfg = resolve_config(algo, task, mix, seed, "smoke")
    run_dir = root / (name or f"{algo}_{cfg.task}_{mix}_s{seed}")
    run_dir.mkdir(parents=True)
    (run_dir / "config.json").write_text(json.dumps(cfg.to_dict(), indent=2))
    n_done = len(curve) if state == "done" else max(1, len(curve) - 1)
    lines = []
    recovery = 0.05 if algo == "rbsl" else 0.0
    for i, (s, c) in enumerate(curve[:n_done]):
        kind = "final" if state == "done" and i == len(curve) - 1 else "eval"
        cyc = cfg.cycles if kind == "final" else (i + 1) * 2
        lines.append({"kind": "train", "cycle": cyc, "updates": cyc * 4, "loss/actor": 1.0 / (i + 1)})
        lines.append({"kind": kind, "cycle": cyc, "updates": cyc * 4, **eval_metrics(s, c, s * 0.9, recovery)})
    (run_dir / "metrics.jsonl").write_text("".join(json.dumps(m) + "\n" for m in lines))
    last = cycle if cycle is not None else (cfg.cycles if state == "done" else 4)
    status: dict[str, Any] = {
        "state": state, "pid": pid if pid is not None else 999_999_999, "pid_start": pid_start or 1,
        "host": socket.gethostname(), "command": "train", "started": T0, "heartbeat": T0 + 42 + seed,
        "cycle": last, "cycles": cfg.cycles, "elapsed_before": 0.0,
        "ended": None if state in ("running", "interrupted") else T0 + 42 + seed, "error": error,
    }  # fmt: skip
    if state == "interrupted":
        status["state"] = "running"  # written by an owner that died
    (run_dir / "status.json").write_text(json.dumps(status))
    if state == "done":
        final = eval_metrics(*curve[-1], curve[-1][0] * 0.9, recovery)
        best_i = max(range(len(curve)), key=lambda i: (curve[i][0], -curve[i][1]))
        summary = {
            "algo": algo, "task": cfg.task, "mix": mix, "seed": seed, "preset": "smoke", "variant": "paper",
            "updates": cfg.cycles * 4, "final": final,
            "best": {"cycle": (best_i + 1) * 2, "metrics": eval_metrics(*curve[best_i], 0.5, recovery)},
            "best_note": "best periodic evaluation", "wall_seconds_last_session": 42.0,
        }  # fmt: skip
        (run_dir / "summary.json").write_text(json.dumps(summary))
    return run_dir


def make_gallery(root: Path) -> None:
    """Runs in every state a user meets, with fixed numbers (the snapshots' data)."""
    make_run(root, "rbsl", 0, curve=((0.3, 8.0), (0.6, 5.0), (0.85, 3.5)))
    make_run(root, "rbsl", 1, curve=((0.2, 9.0), (0.7, 4.0), (0.8, 3.0)))
    make_run(root, "wgcsl", 0, curve=((0.4, 12.0), (0.7, 11.0), (0.8, 10.5)))
    make_run(root, "wgcsl", 1, curve=((0.5, 11.0), (0.6, 10.0), (0.84, 10.6)))
    make_run(root, "amlag", 0, "cancelled", error="cancelled (SIGTERM)")
    make_run(root, "gofar", 0, "interrupted")
    make_run(root, "gcsl", 0, "failed", error="DatasetError: datasets/reach_expert.npz: no such dataset")
    bad = root / "broken_run"
    bad.mkdir()
    (bad / "config.json").write_text("{this is not json")


def make_datasets(folder: Path) -> Path:
    """The shipped Reach pair (real files: the catalog loads each one) and a file with no card."""
    folder.mkdir(parents=True, exist_ok=True)
    shipped = Path(__file__).resolve().parents[1] / "datasets"
    for name in ("reach_expert", "reach_random"):
        for ext in (".npz", ".json"):
            shutil.copyfile(shipped / f"{name}{ext}", folder / f"{name}{ext}")
    (folder / "orphan.npz").write_bytes(b"\0" * 1000)
    return folder
