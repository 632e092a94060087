"""Measure the scripted cost-blind experts against the data targets of issue 3.

Rolls out :class:`rbsl_lab.data.experts.ScriptedExpert` on N seeded episodes per task
(``env.reset(seed=seed + i)``, policy generator ``np.random.default_rng([seed, i])``) and prints
per task the success rate, the mean cost return, the share of episodes with any violation, the
share of successful episodes free of violations and whether each target is met:

* success >= 0.9 (Reach, Push, PickAndPlace) or >= 0.3 (Slide),
* mean cost return in [1.5, 8] (safety matters in the data),
* at least 20% of the successful episodes without a violation (safe behaviour is in the data).

Usage::

    python benchmarks/expert_quality.py [--task push] [--episodes 200] [--seed 0] [--policy expert]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass

import numpy as np

import rbsl_lab
from rbsl_lab.data.experts import make_policy
from rbsl_lab.envs.tasks import TASKS, get_task

#: Minimum success rate per task.
SUCCESS_TARGET = {"reach": 0.9, "push": 0.9, "pickandplace": 0.9, "slide": 0.3}
#: Allowed range of the mean cost return.
COST_RANGE = (1.5, 8.0)
#: Minimum share of successful episodes without any violation.
SAFE_SUCCESS_TARGET = 0.2


@dataclass
class Quality:
    """Aggregate figures of one task's rollouts."""

    task: str
    episodes: int
    success: float
    cost: float
    any_violation: float
    safe_success: float
    seconds: float

    def checks(self) -> dict[str, bool]:
        """Each target and whether it is met."""
        return {
            f"success>={SUCCESS_TARGET[self.task]}": self.success >= SUCCESS_TARGET[self.task],
            f"cost in [{COST_RANGE[0]}, {COST_RANGE[1]}]": COST_RANGE[0] <= self.cost <= COST_RANGE[1],
            f"safe successes>={SAFE_SUCCESS_TARGET:.0%}": self.safe_success >= SAFE_SUCCESS_TARGET,
        }


def evaluate(task: str, episodes: int, seed: int, policy_name: str = "expert") -> Quality:
    """Roll the policy out on ``episodes`` seeded episodes of one task."""
    env = rbsl_lab.envs.make(task)
    policy = make_policy(policy_name, task)
    successes = np.zeros(episodes, dtype=bool)
    costs = np.zeros(episodes)
    t0 = time.perf_counter()
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        policy.reset(obs, np.random.default_rng([seed, i]))
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            costs[i] += info["cost"]
            done = terminated or truncated
        successes[i] = bool(info["is_success"])
    seconds = time.perf_counter() - t0
    env.close()
    violated = costs > 0
    n_success = int(successes.sum())
    safe = float((successes & ~violated).sum() / n_success) if n_success else 0.0
    return Quality(
        task=task,
        episodes=episodes,
        success=float(successes.mean()),
        cost=float(costs.mean()),
        any_violation=float(violated.mean()),
        safe_success=safe,
        seconds=seconds,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="all", help="a task name or 'all' (default)")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", default="expert", help="'expert' (default) or 'random'")
    args = parser.parse_args(argv)
    tasks = list(TASKS) if args.task == "all" else [get_task(args.task).name]
    all_met = True
    for task in tasks:
        q = evaluate(task, args.episodes, args.seed, args.policy)
        checks = q.checks()
        all_met &= all(checks.values())
        verdict = ", ".join(f"{name}: {'ok' if met else 'MISSED'}" for name, met in checks.items())
        print(
            f"{task:13s} n={q.episodes} success={q.success:.3f} cost={q.cost:.2f} "
            f"any_violation={q.any_violation:.3f} safe_successes={q.safe_success:.3f} "
            f"({q.seconds:.1f} s)  [{verdict}]",
            flush=True,
        )
    return 0 if all_met else 1


if __name__ == "__main__":
    sys.exit(main())
