"""Dataset collection speed: episodes per second with 1 and 2 worker processes, and the ratio.

    .venv/bin/python benchmarks/collect_speed.py [--task push] [--policy expert] [--episodes 200]

Both collections produce the same bytes (checked here too); the 2-worker one pays for starting
two fresh processes (spawn), so the ratio approaches 2 only for collections of a few hundred
episodes or more.
"""

from __future__ import annotations

import argparse
import time

from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.data.dataset import content_sha256


def main() -> None:
    """Time one collection per worker count and print episodes/s and the ratio."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="push")
    parser.add_argument("--policy", default="expert")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    cfg = CollectConfig(task=args.task, policy=args.policy, episodes=args.episodes, seed=args.seed)
    rates, sums = {}, {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        ds = collect(cfg, workers=workers)
        dt = time.perf_counter() - t0
        rates[workers] = args.episodes / dt
        sums[workers] = content_sha256(ds.arrays())
        print(f"{workers} worker(s): {args.episodes} episodes in {dt:.1f} s = {rates[workers]:.1f} episodes/s")
    print(f"ratio 2 workers / 1 worker: {rates[2] / rates[1]:.2f}  (same data: {sums[1] == sums[2]})")


if __name__ == "__main__":
    main()
