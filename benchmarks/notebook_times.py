"""Fast-mode wall time of every course notebook, each in a fresh kernel, one at a time.

    .venv/bin/python benchmarks/notebook_times.py [NOTEBOOK ...]

Runs with ``RBSL_LAB_FAST=1`` and ``RBSL_LAB_NO_WIDGETS=1`` (as the tests and the grader do),
prints the seconds per notebook (kernel start included) and the load average before each run,
so a busy machine shows. The target is <= 120 s per notebook on an idle 2-core machine.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

from rbsl_lab.exercises.notebooks import notebooks_dir


def main() -> None:
    paths = [Path(p) for p in sys.argv[1:]] or sorted(notebooks_dir().glob("*.ipynb"))
    env = dict(os.environ, RBSL_LAB_FAST="1", RBSL_LAB_NO_WIDGETS="1")
    print(f"{'notebook':24s} {'seconds':>8s}  load average (1 min) before")
    for path in paths:
        nb = nbformat.read(str(path), as_version=4)
        load = os.getloadavg()[0]
        start = time.perf_counter()
        resources = {"metadata": {"path": str(path.parent)}}
        client = NotebookClient(nb, timeout=600, kernel_name="python3", resources=resources)
        client.execute(env=env)
        print(f"{path.stem:24s} {time.perf_counter() - start:8.1f}  {load:.2f}", flush=True)


if __name__ == "__main__":
    main()
