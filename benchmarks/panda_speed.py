"""Steps per second of PandaPushObstacle against FetchPushObstacle (issue 23: "at least as fast").

    .venv/bin/python benchmarks/panda_speed.py [--blocks 11] [--block-steps 300]

Blocks of ``--block-steps`` steps of each task are interleaved (Panda, Fetch, Panda, ...), each
timed in process CPU time with the same seeded random actions and a reset every 50 steps; the
ratio Panda / Fetch of each adjacent pair is taken and the median over pairs printed, with the
contacts per step of each (the Panda's collision meshes touch only the world: no self-collision
pairs). Also timed: the Panda scene's ``control="joint"`` variant stepped through
``step_joint_targets`` (the deployment example's path), IK not included. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np

import rbsl_lab


def run_block(env: Any, actions: np.ndarray, seed: int, joint: bool = False) -> float:
    """CPU seconds for ``len(actions)`` steps, resetting every 50."""
    u = env.unwrapped
    t0 = time.process_time()
    env.reset(seed=seed)
    for i, a in enumerate(actions):
        if joint:
            u.step_joint_targets(u.data.qpos[u.arm_qpos] + 0.02 * a[:7])
            if (i + 1) % 50 == 0:
                env.reset(seed=seed + i)
            continue
        _, _, term, trunc, _ = env.step(a[:4])
        if term or trunc:
            env.reset(seed=seed + i)
    return time.process_time() - t0


def contacts(env: Any, actions: np.ndarray) -> float:
    """Mean MuJoCo contacts per step over ``actions``."""
    env.reset(seed=1)
    out = []
    for a in actions:
        env.step(a[:4])
        out.append(env.unwrapped.data.ncon)
    return float(np.mean(out))


def main() -> None:
    """Print the steps/s of both tasks and their median ratio."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--blocks", type=int, default=11)
    parser.add_argument("--block-steps", type=int, default=300)
    args = parser.parse_args()
    panda = rbsl_lab.envs.make("panda_push")
    fetch = rbsl_lab.envs.make("push")
    joint = rbsl_lab.envs.make("panda_push", control="joint")
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (args.block_steps, 7)).astype(np.float32)
    for env in (panda, fetch):  # warm up
        run_block(env, actions[:50], 0)
    run_block(joint, actions[:50], 0, joint=True)
    ratios, tp, tf, tj = [], [], [], []
    for b in range(args.blocks):
        p = run_block(panda, actions, b)
        f = run_block(fetch, actions, b)
        j = run_block(joint, actions, b, joint=True)
        tp.append(p)
        tf.append(f)
        tj.append(j)
        ratios.append(f / p)
    n = args.block_steps
    cp, cf = contacts(panda, actions), contacts(fetch, actions)
    print(f"PandaPushObstacle (ee, IK)   {n / statistics.median(tp):8.0f} steps/s  contacts/step {cp:.1f}")
    print(f"FetchPushObstacle           {n / statistics.median(tf):8.0f} steps/s  contacts/step {cf:.1f}")
    print(f"PandaPushObstacle (joint)   {n / statistics.median(tj):8.0f} steps/s  (step_joint_targets, no IK)")
    print(
        f"speed ratio Panda / Fetch: median {statistics.median(ratios):.2f} over {args.blocks} block pairs "
        f"(range {min(ratios):.2f}-{max(ratios):.2f}; >= 1 means the Panda task is at least as fast)"
    )


if __name__ == "__main__":
    main()
