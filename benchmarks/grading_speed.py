"""How long `rbsl-lab exercises grade` takes for a class: N generated students x the ten notebooks.

Students are generated from the course notebooks: a third hand in the reference solutions, a
third the student export (stubs, "not done"), a third the solutions with one exercise replaced
by a wrong answer. The class is graded once, sandboxed, in the default mode (exercise and
import cells), with ``--workers``; the script prints the wall time, the time per notebook and
the load average it ran under, and checks that the grades are the expected ones (so a fast
but broken grader does not look good). It prints; it asserts no time.

    .venv/bin/python benchmarks/grading_speed.py --students 30 --workers 2
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import nbformat

from rbsl_lab.exercises.grading import grade
from rbsl_lab.exercises.notebooks import export_student, notebooks_dir
from rbsl_lab.exercises.registry import EXERCISES

WRONG_CELL = "def switch_mask(q_c, limit):\n    return q_c >= limit\n"


def make_class(root: Path, n: int) -> dict[str, str]:
    """Write ``n`` student folders under ``root``; the kind of each (right, stub, wrong)."""
    source = notebooks_dir()
    stubs = root / "_stubs"
    export_student(source, stubs)
    kinds: dict[str, str] = {}
    for i in range(n):
        name = f"student{i + 1:02d}"
        folder = root / name
        kind = ("right", "stub", "wrong")[i % 3]
        shutil.copytree(stubs if kind == "stub" else source, folder, ignore=shutil.ignore_patterns("agents", "results"))
        if kind == "wrong":
            path = folder / "06_switching.ipynb"
            nb = nbformat.read(str(path), as_version=4)
            cell = next(c for c in nb.cells if c.cell_type == "code" and c.source.startswith("def switch_mask"))
            cell.source = WRONG_CELL
            nbformat.write(nb, str(path))
        kinds[name] = kind
    shutil.rmtree(stubs)
    return kinds


def main() -> None:
    """Generate the class, grade it, print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--students", type=int, default=30)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--run-all", action="store_true", help="grade whole notebooks instead")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="rbsl-grading-bench-"))
    try:
        kinds = make_class(root, args.students)
        folders = [root / s for s in kinds]
        n_nb = sum(len(list(f.glob("*.ipynb"))) for f in folders)
        load_before = os.getloadavg()
        t0 = time.perf_counter()
        report = grade(folders, workers=args.workers, run_all=args.run_all)
        wall = time.perf_counter() - t0
        load_after = os.getloadavg()
        bad = []
        for g in report.grades:
            kind = kinds[g.student]
            want = "pass" if kind == "right" or (kind == "wrong" and g.exercise != "switch_mask") else "fail"
            if g.status != want:
                bad.append(f"{g.student}/{g.exercise}: {g.status} ({g.reason})")
        mode = "--run-all" if args.run_all else "default (exercise + import cells)"
        print(
            f"graded {args.students} students x {n_nb // args.students} notebooks ({n_nb} notebooks, "
            f"{len(report.grades)} grades, {len(EXERCISES)} exercises each) with --workers {args.workers}, {mode}"
        )
        print(f"sandboxed: {report.sandboxed}; cores: {os.cpu_count()}")
        print(f"wall time: {wall:.1f} s ({wall / 60:.2f} min), {wall / n_nb:.2f} s per notebook")
        print(f"load average (1 min) before {load_before[0]:.2f}, after {load_after[0]:.2f}")
        print("grades as expected" if not bad else f"UNEXPECTED GRADES ({len(bad)}): " + "; ".join(bad[:5]))
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
