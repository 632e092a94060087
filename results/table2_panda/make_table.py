"""Table II (the paper's Panda push with an obstacle) from a sweep's run directories.

    .venv/bin/python results/table2_panda/make_table.py RUNS_ROOT [--out results/table2_panda]

For every ``<algo>_panda_push_<mix>_s<seed>`` run under ``RUNS_ROOT`` it reads the final
evaluation (``evals/final.npz``: 100 episodes, the same scenes for every run) and reports per
algorithm, mean +- std over seeds: success rate, discounted return ``sum_t 0.98^t r_t`` (0/1
reward, the release's ``sum gamma^t (r + 1)`` with its -1/0 reward), and cost return on both
boxes: the paper's (stored per step by the evaluation) and the release's, recomputed here from
the stored block and obstacle positions (``CostBox.release``), beside the paper's Table II.
Writes ``table2.md`` and ``table2.csv`` (one row per run) into ``--out``, atomically.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import sys
from pathlib import Path

import numpy as np

from rbsl_lab.envs import PANDA_PUSH, CostBox, compute_cost

#: The paper's Table II (success %, discounted return, cost return).
PAPER = {"wgcsl": (78.3, 11.862, 1.493), "rbsl": (96.7, 17.056, 0.978)}
GAMMA = 0.98


def run_row(run: Path) -> dict[str, float | str | int]:
    """One run's final-evaluation figures."""
    cfg = json.loads((run / "config.json").read_text())
    ep = np.load(run / "evals" / "final.npz")
    discount = GAMMA ** np.arange(ep["reward"].shape[1])
    release = compute_cost(
        ep["ag"][:, 1:], ep["obstacle"][:, None, :], ep["goal"][:, None, :], CostBox.release(PANDA_PUSH)
    )
    return {
        "algo": cfg["algo"],
        "seed": int(cfg["seed"]),
        "mix": cfg["mix"],
        "preset": cfg["preset"],
        "episodes": int(ep["success"].shape[0]),
        "success": float(ep["success"].mean()),
        "discounted_return": float((ep["reward"] * discount).sum(1).mean()),
        "cost_paper_box": float(ep["cost"].sum(1).mean()),
        "cost_release_box": float(release.sum(1).mean()),
        "recovery_frac": float(ep["recovery"].mean()),
    }


def _atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def main() -> int:
    """Build the table; one line and exit 2 on bad input."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("root", type=Path)
    p.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    args = p.parse_args()
    runs = sorted(d for d in args.root.glob("*_panda_push_*") if (d / "evals" / "final.npz").is_file())
    if not runs:
        print(f"make_table: error: no finished panda_push runs under {args.root}", file=sys.stderr)
        return 2
    rows = [run_row(r) for r in runs]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    lines = [
        "| algorithm | seeds | success rate (%) | discounted return | cost return (paper box) | "
        "cost return (release box) | pi_r steps | paper: success / disc. return / cost |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for algo in ("wgcsl", "rbsl"):
        rs = [r for r in rows if r["algo"] == algo]
        if not rs:
            continue

        def ms(key: str, scale: float = 1.0, rs: list[dict[str, float | str | int]] = rs) -> str:
            v = np.array([float(r[key]) for r in rs]) * scale
            return f"{v.mean():.3f} +- {v.std():.3f}" if scale == 1.0 else f"{v.mean():.1f} +- {v.std():.1f}"

        ps, pd, pc = PAPER[algo]
        seeds = ",".join(str(r["seed"]) for r in rs)
        rec = ms("recovery_frac") if algo == "rbsl" else "-"
        lines.append(
            f"| {algo.upper() if algo == 'wgcsl' else 'RbSL'} | {seeds} | {ms('success', 100.0)} | "
            f"{ms('discounted_return')} | {ms('cost_paper_box')} | {ms('cost_release_box')} | {rec} | "
            f"{ps} / {pd} / {pc} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    _atomic(args.out / "table2.csv", buf.getvalue())
    _atomic(args.out / "table2.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
