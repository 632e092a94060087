"""Gradient updates per second of each algorithm at the tiny and paper presets.

    .venv/bin/python benchmarks/update_speed.py [--seconds 5] [--algos gcsl,wgcsl,rbsl] [--threads 1]

An "update" is one gradient step of one side (a goal-side update: critic + actor; a recovery
update: Q_r + Q_C + pi_r), counted as the release counts them (its RbSL cycle is 30 recovery +
20 goal updates). Batches come from a synthetic Push dataset of 400 episodes with the real
shapes. The ratio column compares with the authors' release at its own size (3 x 256, batch
512): ~15 updates/s for RbSL on these 2 cores (../shared/STACK.md).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.data.dataset import EpisodeDataset
from rbsl_lab.train import build

RELEASE_RBSL_UPDATES_PER_S = 15.0


def synthetic_push(n: int = 400, seed: int = 0) -> EpisodeDataset:
    """Random arrays with a real dataset's shapes and a few rewards and costs."""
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


def measure(algo: str, preset: str, seconds: float, threads: int) -> float:
    """Updates per second of ``algo`` at ``preset`` over about ``seconds`` of training."""
    cfg = resolve_config(algo, "push", "0.5-0.5", preset=preset, threads=threads)
    run = build(cfg, synthetic_push())

    def goal_batch():  # type: ignore[no-untyped-def]
        return run.goal_sampler.sample(run.rng, cfg.batch_size)

    def rec_batch():  # type: ignore[no-untyped-def]
        assert run.recovery_sampler is not None
        return run.recovery_sampler.sample(run.rng, cfg.recovery_batch_size)

    per_cycle = cfg.updates_per_cycle
    run.agent.train_cycle(goal_batch, rec_batch if run.recovery_sampler else None)  # warm up
    cycles, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        run.agent.train_cycle(goal_batch, rec_batch if run.recovery_sampler else None)
        cycles += 1
    return cycles * per_cycle / (time.perf_counter() - t0)


def main() -> None:
    """Print updates/s per algorithm and preset, and the ratio to the release's RbSL."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="timing budget per cell")
    parser.add_argument("--algos", default="gcsl,wgcsl,gofar,amlag,rbsl")
    parser.add_argument("--presets", default="tiny,paper")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: 1 tiny, 2 paper)")
    args = parser.parse_args()
    print(f"{'algo':<8}{'preset':<8}{'threads':>8}{'updates/s':>12}{'vs release RbSL (15/s)':>24}")
    for preset in args.presets.split(","):
        for algo in args.algos.split(","):
            threads = args.threads or (1 if preset == "tiny" else 2)
            torch.set_num_threads(threads)
            ups = measure(algo, preset, args.seconds, threads)
            print(f"{algo:<8}{preset:<8}{threads:>8}{ups:>12.1f}{ups / RELEASE_RBSL_UPDATES_PER_S:>23.1f}x")


if __name__ == "__main__":
    main()
