"""Tables of a study that ``rbsl-lab table`` does not print: the budget's learning target and wall times.

    python scripts/study_tables.py budget STUDY DATA_DIR   # GCSL 1-0 per task beside the expert's success
    python scripts/study_tables.py times STUDY [STUDY ...]  # wall time per run and per study
    python scripts/study_tables.py pair ALGO TASK MIX NAME_A DIR_A NAME_B DIR_B  # two ways, seed by seed
    python scripts/study_tables.py false-alarms [SEEDS]  # how often pair's rule flags a change that is none

``budget`` reads each run's final evaluation (``summary.json``) and each task's expert success
from the dataset card in DATA_DIR (``<task>_expert.json``); the target is half the expert's
success. ``times`` reads ``summary.json`` (the run's own training time) and ``status.json``
(start and end of the last session): a study's wall time is the union of its runs'
start-to-end intervals, so runs that shared the machine count once. ``pair`` sets the final
evaluations of one cell's runs under DIR_A (e.g. float32) beside those under DIR_B (e.g. bf16),
seed by seed (DIR may be several folders, comma-separated: a later folder's run of a seed
replaces an earlier one's), and says for success and cost return whether B's mean is within the seed-to-seed
spread of A's: ``|mean_B - mean_A| <= max(std_A, std_B)`` (standard deviations over seeds).
``false-alarms`` draws both ways' SEEDS (default 3) numbers from one normal distribution, many
times, and prints how often that rule calls one number, and either of two independent numbers,
"outside": the rate at which it flags a change that changes nothing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from rbsl_lab.results import PAPER_NAMES, TASK_TITLES, aggregate, collect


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


def pair(algo: str, task: str, mix: str, a: tuple[str, list[Path]], b: tuple[str, list[Path]]) -> str:
    """Markdown: one cell's final success and cost return per seed under two sets of folders, and a verdict.

    A later folder's run of a seed replaces an earlier folder's.
    """
    per: list[dict[int, tuple[float, float]]] = []
    for _, roots in (a, b):
        runs = {}
        for root in roots:
            for r in collect(root):
                if (r["algo"], r["task"], r["mix"]) == (algo, task, mix):
                    runs[int(r["seed"])] = (float(r["final"]["eval/success"]), float(r["final"]["eval/cost_return"]))
        per.append(runs)
    seeds = sorted(set(per[0]) & set(per[1]))
    if not seeds:
        sys.exit(f"study_tables.py pair: no seed of {algo} {task} {mix} is finished under both folders")
    which = f"seed{'s' * (len(seeds) > 1)} {', '.join(map(str, seeds))}"
    lines = [
        f"| {PAPER_NAMES.get(algo, algo)}, {TASK_TITLES[task]} {mix}, {which} "
        "| success per seed | success | cost return per seed | cost return |",
        "|---|---|---|---|---|",
    ]
    stats = []
    for (name, _), runs in zip((a, b), per, strict=True):
        sx = np.array([runs[k][0] for k in seeds])
        cx = np.array([runs[k][1] for k in seeds])
        stats.append((sx.mean(), sx.std(), cx.mean(), cx.std()))
        lines.append(
            f"| {name} | {', '.join(f'{v:.2f}' for v in sx)} | {sx.mean():.3f} ± {sx.std():.3f} "
            f"| {', '.join(f'{v:.2f}' for v in cx)} | {cx.mean():.2f} ± {cx.std():.2f} |"
        )
    (sa, ssa, ca, csa), (sb, ssb, cb, csb) = stats
    if len(seeds) < 2:
        one = f"- one seed: {b[0]} minus {a[0]} is {sb - sa:+.3f} in success, {cb - ca:+.2f} in cost"
        return "\n".join(lines) + "\n\n" + one + "\n"
    verdicts = []
    for what, ma, sda, mb, sdb in (("success", sa, ssa, sb, ssb), ("cost return", ca, csa, cb, csb)):
        within = abs(mb - ma) <= max(sda, sdb)
        verdicts.append(
            f"- {what}: {b[0]} minus {a[0]} is {mb - ma:+.3f}, "
            f"{'within' if within else 'outside'} the seed-to-seed spread (the larger std: {max(sda, sdb):.3f})"
        )
    return "\n".join(lines) + "\n\n" + "\n".join(verdicts) + "\n"


def false_alarms(seeds: int = 3, trials: int = 200_000, seed: int = 0) -> str:
    """How often :func:`pair`'s rule says "outside" for two ways drawn from one distribution."""
    rng = np.random.default_rng(seed)
    draws = rng.normal(size=(4, trials, seeds))  # ways A and B, for two independent numbers
    mean, std = draws.mean(-1), draws.std(-1)
    outside = np.abs(mean[1::2] - mean[0::2]) > np.maximum(std[1::2], std[0::2])  # (2, trials)
    return (
        f"{seeds} seeds per way, both ways from one normal distribution, {trials} trials:\n"
        f"- one number outside the spread: {outside[0].mean():.3f}\n"
        f"- either of two independent numbers (success, cost) outside: {outside.any(0).mean():.3f}\n"
    )


def main(argv: list[str]) -> None:
    """Print the table named by ``argv[0]``."""
    if argv[:1] == ["budget"] and len(argv) == 3:
        sys.stdout.write(budget(Path(argv[1]), Path(argv[2])))
    elif argv[:1] == ["times"] and len(argv) >= 2:
        sys.stdout.write(times([Path(p) for p in argv[1:]]))
    elif argv[:1] == ["pair"] and len(argv) == 8:
        algo, task, mix, name_a, dir_a, name_b, dir_b = argv[1:]
        dirs_a, dirs_b = ([Path(d) for d in dirs.split(",")] for dirs in (dir_a, dir_b))
        sys.stdout.write(pair(algo, task, mix, (name_a, dirs_a), (name_b, dirs_b)))
    elif argv[:1] == ["false-alarms"] and len(argv) <= 2:
        sys.stdout.write(false_alarms(int(argv[1]) if len(argv) == 2 else 3))
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
