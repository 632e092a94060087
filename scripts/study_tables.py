"""Tables of a study that ``rbsl-lab table`` does not print: the budget's learning target and wall times.

    python scripts/study_tables.py budget STUDY DATA_DIR   # GCSL 1-0 per task beside the expert's success
    python scripts/study_tables.py times STUDY [STUDY ...]  # wall time per run and per study

``budget`` reads each run's final evaluation (``summary.json``) and each task's expert success
from the dataset card in DATA_DIR (``<task>_expert.json``); the target is half the expert's
success. ``times`` reads ``summary.json`` (the run's own training time) and ``status.json``
(start and end of the last session): a study's wall time runs from its first start to its
last end, so it counts the runs that shared the machine once.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from rbsl_lab.results import TASK_TITLES, aggregate, collect


def budget(study: Path, data_dir: Path) -> str:
    """Markdown: per task, GCSL 1-0's final success (mean +- std over seeds) and the target."""
    lines = [
        "| task | expert success (dataset card) | target: half of it | GCSL 1-0 success | seeds | met |",
        "|---|---|---|---|---|---|",
    ]
    for c in aggregate(collect(study)):
        if c.algo != "gcsl" or c.mix != "1-0":
            continue
        expert = json.loads((data_dir / f"{c.task}_expert.json").read_text())["success_rate"]
        met = "yes" if c.success_mean >= expert / 2 else "no"
        lines.append(
            f"| {TASK_TITLES[c.task]} | {expert:.3f} | {expert / 2:.3f} | {c.success_mean:.3f} ± {c.success_std:.3f} "
            f"| {len(c.seeds)} | {met} |"
        )
    return "\n".join(lines) + "\n"


def _busy_minutes(starts: list[float], ends: list[float]) -> float:
    """Length of the union of the intervals ``[start, end]`` (seconds in), in minutes."""
    busy, reach = 0.0, float("-inf")
    for a, b in sorted(zip(starts, ends, strict=True)):
        if b > reach:
            busy += b - max(a, reach)
            reach = b
    return busy / 60 if starts else float("nan")


def times(studies: list[Path]) -> str:
    """Markdown: mean training minutes per (study, algorithm, cell), then each study's wall time."""
    lines = ["| study | algorithm | task | mix | runs | minutes per run (mean, min-max) |", "|---|---|---|---|---|---|"]
    totals = []
    for study in studies:
        groups: dict[tuple[str, str, str], list[float]] = {}
        starts, ends = [], []
        for path in sorted(study.rglob("summary.json")):
            s = json.loads(path.read_text())
            groups.setdefault((s["algo"], s["task"], s["mix"]), []).append(s["wall_seconds_last_session"] / 60)
            status = path.parent / "status.json"
            if status.exists():
                st = json.loads(status.read_text())
                if st.get("started") and st.get("ended"):
                    starts.append(st["started"])
                    ends.append(st["ended"])
        for (algo, task, mix), mins in sorted(groups.items()):
            m = np.array(mins)
            lines.append(
                f"| {study.name} | {algo} | {task} | {mix} | {len(m)} | {m.mean():.1f} ({m.min():.1f}-{m.max():.1f}) |"
            )
        n = sum(len(v) for v in groups.values())
        totals.append(
            f"- {study.name}: {n} runs; the machine was busy with them for {_busy_minutes(starts, ends):.0f} minutes "
            "(the union of the runs' last start-to-end intervals, so runs made in several sessions add up)"
        )
    return "\n".join(lines) + "\n\n" + "\n".join(totals) + "\n"


def main(argv: list[str]) -> None:
    """Print the table named by ``argv[0]``."""
    if argv[:1] == ["budget"] and len(argv) == 3:
        sys.stdout.write(budget(Path(argv[1]), Path(argv[2])))
    elif argv[:1] == ["times"] and len(argv) >= 2:
        sys.stdout.write(times([Path(p) for p in argv[1:]]))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
