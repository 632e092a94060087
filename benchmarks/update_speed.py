"""RbSL gradient updates per second, each speed path on and off, on the same shapes, as ratios.

    .venv/bin/python benchmarks/update_speed.py [--sizes tiny,budget,paper] [--seconds 4]
        [--against REV] [--algo rbsl] [--repeats 1] [--cores 1,2]

Sizes: ``tiny`` (3 x 128, goal batch 256, recovery batch 128), ``budget`` (the learning budget
of the README's larger Push run: tiny with ``hidden=256``), ``paper`` (3 x 256, batch 512 on
both sides: the release's size). Paths, per size:

* one thread: ``before`` (the code at ``--against``, default the last commit before the
  bit-identical speed-ups), ``heap_off`` (this tree with glibc's default heap,
  ``RBSL_LAB_KEEP_HEAP=0``; see ``rbsl_lab/heap.py``), ``default`` (this tree: the same floats
  as ``before``), ``bf16``, ``onednn`` (the linear layers on oneDNN's float32 kernels,
  :mod:`rbsl_lab.algos.onednn`);
* two cores: ``before``, ``default``, ``bf16`` and ``onednn`` with two torch threads, then
  ``side_threads`` (one thread per side), ``bf16+side_threads`` and ``onednn+side_threads``.

``--clock wall`` (default) times each cell by the wall clock. ``--clock cpu`` times it by the
cell's own CPU seconds instead, which another process's load inflates far less (on a machine
whose cores are busy with training, a one-thread cell's wall time includes its waits for a
core); it is a one-thread measure, so with it the two-core rows are left out.

An "update" is one gradient step of one side (goal: critic + actor; recovery: Q_r + Q_C +
pi_r), counted as the release counts them (its RbSL cycle is 30 recovery + 20 goal updates).
Every cell runs in its own process (fresh allocator, fresh threads) on a synthetic Push dataset
of 400 episodes with the real shapes; cells are interleaved by size. The machine is shared:
the load average is printed, and ratios within one size are the numbers to read. The release's
RbSL at its own size: 12.4 updates/s on one thread (measured beside rbsl_lab, issue 15), ~15
on two (../shared/STACK.md). ``vs release`` divides by those rates, measured on another day;
``via before`` (paper size, one thread) is a same-run ratio instead: the path's rate over
``before``'s in this run, times 25.9 / 12.4, the rates of rbsl_lab at the time (``before`` is the
code of then, before the speed-ups) and of the release measured side by side in issue 15.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

#: The last commit before the bit-identical speed-ups (in-place ReLU, shared inputs, row gathers).
DEFAULT_AGAINST = "8bd6703"
RELEASE_UPDATES_PER_S = {1: 12.4, 2: 15.0}
#: rbsl_lab's rate over the release's, one thread, paper size, measured side by side (issue 15).
BEFORE_OVER_RELEASE = 25.9 / 12.4
SIZES: dict[str, tuple[str, dict[str, Any]]] = {
    "tiny": ("tiny", {}),
    "budget": ("tiny", {"hidden": 256}),
    "paper": ("paper", {}),
}
#: (label, source "before"/"new", torch threads, switches); ``keep_heap`` is the environment's
#: ``RBSL_LAB_KEEP_HEAP``, the others are config fields.
PATHS: list[tuple[str, str, int, dict[str, bool]]] = [
    ("before", "before", 1, {}),
    ("heap_off", "new", 1, {"keep_heap": False}),
    ("default", "new", 1, {}),
    ("bf16", "new", 1, {"bf16": True}),
    ("onednn", "new", 1, {"onednn": True}),
    ("before", "before", 2, {}),
    ("default", "new", 2, {}),
    ("bf16", "new", 2, {"bf16": True}),
    ("onednn", "new", 2, {"onednn": True}),
    ("side_threads", "new", 1, {"side_threads": True}),
    ("bf16+side_threads", "new", 1, {"bf16": True, "side_threads": True}),
    ("onednn+side_threads", "new", 1, {"onednn": True, "side_threads": True}),
]


def synthetic_push(n: int = 400, seed: int = 0) -> Any:
    """Random arrays with a real dataset's shapes and a few rewards and costs."""
    from rbsl_lab.data.dataset import EpisodeDataset

    rng = np.random.default_rng(seed)
    t = 50
    ag = rng.normal(1.3, 0.1, (n, t + 1, 3)).astype(np.float32)
    o = rng.normal(0.0, 1.0, (n, t + 1, 37)).astype(np.float32)
    o[:, :, 3:6] = ag
    r = (rng.random((n, t)) < 0.2).astype(np.float32)
    c = (rng.random((n, t)) < 0.1).astype(np.float32)
    return EpisodeDataset(
        task="push",
        o=o,
        ag=ag,
        g=np.repeat(ag[:, -1:], t, axis=1),
        u=rng.uniform(-1, 1, (n, t, 4)).astype(np.float32),
        r=r,
        c=c,
        source=(np.arange(n) % 2).astype(np.int8),
        obstacle=np.zeros((n, 3), np.float32),
        seed=np.arange(n, dtype=np.int64),
    )


def measure_cell(
    algo: str, size: str, threads: int, switches: dict[str, Any], seconds: float, clock: str = "wall"
) -> dict[str, Any]:
    """Updates/s of ``algo`` at ``size`` (in this process: call it from a fresh one).

    ``clock``: ``wall`` (``time.perf_counter``) or ``cpu`` (``time.process_time``).
    """
    import torch

    import rbsl_lab
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.train import build

    preset, over = SIZES[size]
    switches = {k: v for k, v in switches.items() if k != "keep_heap"}  # the environment's, not a field
    cfg = resolve_config(algo, "push", "0.5-0.5", preset=preset, threads=threads, **over, **switches)
    run = build(cfg, synthetic_push())
    torch.set_num_threads(threads)

    def goal_batch():  # type: ignore[no-untyped-def]
        return run.goal_sampler.sample(run.rng, cfg.batch_size)

    def rec_batch():  # type: ignore[no-untyped-def]
        assert run.recovery_sampler is not None
        return run.recovery_sampler.sample(run.rng, cfg.recovery_batch_size)

    rec = rec_batch if run.recovery_sampler else None
    now = time.perf_counter if clock == "wall" else time.process_time
    run.agent.train_cycle(goal_batch, rec)  # warm up
    cycles, t0 = 0, now()
    while cycles < 2 or now() - t0 < seconds:
        run.agent.train_cycle(goal_batch, rec)
        cycles += 1
    ups = cycles * cfg.updates_per_cycle / (now() - t0)
    return {"updates_per_s": ups, "source": str(Path(rbsl_lab.__file__).parent)}


def _worker(args: argparse.Namespace) -> None:
    src, algo, size, threads, switches, seconds, clock = json.loads(args.cell)
    if src:
        sys.path.insert(0, src)
    print(json.dumps(measure_cell(algo, size, threads, switches, seconds, clock)))


def _before_tree(rev: str, into: Path) -> Path:
    """``rbsl_lab/`` as of ``rev`` (``git archive``), unpacked under ``into``."""
    repo = Path(__file__).resolve().parent.parent
    archive = subprocess.run(["git", "-C", str(repo), "archive", rev, "rbsl_lab"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def _run_cell(
    src: str, algo: str, size: str, threads: int, switches: dict[str, bool], seconds: float, clock: str
) -> float:
    cell = json.dumps([src, algo, size, threads, switches, seconds, clock])
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)}
    env["RBSL_LAB_KEEP_HEAP"] = "1" if switches.get("keep_heap", True) else "0"  # not the caller's
    proc = subprocess.run(
        [sys.executable, __file__, "--cell", cell], capture_output=True, text=True, env=env, check=False
    )
    if proc.returncode != 0:
        raise SystemExit(f"cell {cell} failed:\n{proc.stderr}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    if src and not out["source"].startswith(src):
        raise SystemExit(f"cell {cell} imported {out['source']}, not the tree at {src}")
    return float(out["updates_per_s"])


def main() -> None:
    """Print updates/s per size and path, with ratios to ``before``, ``default`` and the release."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sizes", default="tiny,budget,paper")
    parser.add_argument("--seconds", type=float, default=4.0, help="timing budget per cell (at least 2 cycles)")
    parser.add_argument("--algo", default="rbsl")
    parser.add_argument("--against", default=DEFAULT_AGAINST, help="git revision of 'before' ('' to skip it)")
    parser.add_argument("--repeats", type=int, default=1, help="rounds per cell (the median is printed)")
    parser.add_argument("--cores", default="1,2", help="which rows: one-thread (1), two-core (2) or both")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall", help="time cells by wall or CPU seconds")
    parser.add_argument("--cell", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.cell:
        _worker(args)
        return
    cores_wanted = args.cores.split(",")
    if args.clock == "cpu" and "2" in cores_wanted:
        cores_wanted = ["1"]
        print("--clock cpu: one-thread rows only (CPU seconds are not a two-core rate)")
    load = os.getloadavg()[0]
    print(f"load average at start: {load:.2f} on {os.cpu_count()} CPUs; algo {args.algo}; clock {args.clock}")
    with tempfile.TemporaryDirectory(prefix="update_speed_") as tmp:
        before_src = str(_before_tree(args.against, Path(tmp))) if args.against else None
        print(f"{'size':<8}{'cores':>6}  {'path':<20}{'updates/s':>10}", end="")
        print(f"{'vs before':>11}{'vs default':>12}{'vs release':>12}{'via before':>12}")
        for size in args.sizes.split(","):
            rates: dict[tuple[str, int], list[float]] = {}
            for _ in range(args.repeats):
                for label, source, threads, switches in PATHS:
                    if source == "before" and before_src is None:
                        continue
                    if str(2 if threads == 2 or switches.get("side_threads") else 1) not in cores_wanted:
                        continue
                    src = before_src if source == "before" else ""
                    ups = _run_cell(src or "", args.algo, size, threads, switches, args.seconds, args.clock)
                    cores = 2 if threads == 2 or switches.get("side_threads") else 1
                    rates.setdefault((label, cores), []).append(ups)
            for (label, cores), values in rates.items():
                ups = float(np.median(values))
                before = rates.get(("before", cores))
                default = float(np.median(rates[("default", cores)]))
                vs_before = f"{ups / float(np.median(before)):.2f}x" if before else "-"
                vs_release = f"{ups / RELEASE_UPDATES_PER_S[cores]:.2f}x" if size == "paper" else "-"
                via = "-"
                if size == "paper" and cores == 1 and before:
                    via = f"{ups / float(np.median(before)) * BEFORE_OVER_RELEASE:.2f}x"
                row = f"{size:<8}{cores:>6}  {label:<20}{ups:>10.1f}"
                print(f"{row}{vs_before:>11}{ups / default:>11.2f}x{vs_release:>12}{via:>12}", flush=True)


if __name__ == "__main__":
    main()
