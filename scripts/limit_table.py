"""Print RbSL's final checkpoints at several limits: mean +- std over runs (population std).

    python scripts/limit_table.py RUN_DIR [RUN_DIR ...]

Reads each run's ``summary.json`` (the final evaluation at the training limit) and the
``evals_readme_*.json`` files that ``scripts/readme_results.sh`` writes with ``rbsl-lab eval --json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def main(run_dirs: list[Path]) -> None:
    """Print one Markdown row per evaluation setting found in the run directories."""
    settings: dict[str, list[dict[str, float]]] = {}
    for run in run_dirs:
        summary = json.loads((run / "summary.json").read_text())
        cfg = json.loads((run / "config.json").read_text())
        settings.setdefault(f"switching at l = {cfg['cost_limit']:g} (training limit)", []).append(summary["final"])
        for path in sorted(run.glob("evals_readme_*.json")):
            rec = json.loads(path.read_text())
            if path.name == "evals_readme_pi_g.json":
                label = "pi_g alone (--no-recovery)"
            else:
                lim = rec["limit"]
                label = f"switching at l = {lim['per_episode']:g} (Q_C > {lim['q_c']:.3f})"
            settings.setdefault(label, []).append(rec["final"])
    print(
        f"| {len(run_dirs)} runs, final checkpoint, 100 episodes | success | cost return, paper's box "
        "| cost return, release's box | pi_r share |"
    )
    print("|---|---|---|---|---|")
    for label, evs in sorted(settings.items(), key=lambda kv: -np.mean([e["eval/recovery_frac"] for e in kv[1]])):
        s = np.array([e["eval/success"] for e in evs])
        c = np.array([e.get("eval/cost_return_paper", e["eval/cost_return"]) for e in evs])
        r = np.array([e.get("eval/cost_return_release", np.nan) for e in evs])  # nan: run before both boxes
        f = np.array([e["eval/recovery_frac"] for e in evs])
        release = "-" if np.isnan(r).any() else f"{r.mean():.2f} +- {r.std():.2f}"
        print(
            f"| {label} | {s.mean():.3f} +- {s.std():.3f} | {c.mean():.2f} +- {c.std():.2f} | {release} "
            f"| {f.mean():.3f} |"
        )


if __name__ == "__main__":
    main([Path(p) for p in sys.argv[1:]])
