"""Steps per second of each obstacle task against its plain Fetch task, and where the time goes.

    .venv/bin/python benchmarks/env_speed.py [--blocks 15] [--block-steps 500] [--tasks push,slide]

Speed: for each task, blocks of ``--block-steps`` steps of the obstacle task and of the stock
Fetch v4 task are interleaved (obstacle, plain, obstacle, ...), each timed in process CPU time
with the same seeded random actions and a reset every 50 steps; the ratio of each adjacent pair
is taken and the median over pairs reported (one wall-clock run of a task against itself varies
0.93-1.18 here, so single comparisons mean little). Target: ratio >= 0.85.

Profile: per-call times of the parts of a step that differ between the two: the 20 physics
substeps (with the obstacle's collisions on, and with them switched off: the difference is the
price of the extra collision pairs), the observation, and the cost function; plus contacts per
step and the obstacle's candidate collision pairs.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from typing import Any, cast

import gymnasium as gym
import mujoco
import numpy as np

import rbsl_lab
from rbsl_lab.envs import TASKS
from rbsl_lab.envs.fetch_obstacle import FetchObstacleEnv
from rbsl_lab.envs.robotics import register_plain_fetch

register_plain_fetch()


def run_block(env: gym.Env[Any, Any], actions: np.ndarray, seed: int) -> float:
    """CPU seconds for ``len(actions)`` steps, resetting every 50."""
    t0 = time.process_time()
    env.reset(seed=seed)
    for i, a in enumerate(actions):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset(seed=seed + i)
    return time.process_time() - t0


def per_call(fn: Callable[[], Any], n: int, repeats: int = 5) -> float:
    """Microseconds per call of ``fn``: the median over ``repeats`` runs of ``n`` calls."""
    runs = []
    for _ in range(repeats):
        t0 = time.process_time()
        for _ in range(n):
            fn()
        runs.append((time.process_time() - t0) / n * 1e6)
    return statistics.median(runs)


def profile(name: str, n: int) -> dict[str, float]:
    """Per-part timings (microseconds) and contact counts of one task."""
    # gymnasium_robotics is already imported (without its notice) by register_plain_fetch above
    from gymnasium_robotics.envs.fetch.fetch_env import MujocoFetchEnv

    spec = TASKS[name]
    obst = rbsl_lab.envs.make(name).unwrapped
    assert isinstance(obst, FetchObstacleEnv)
    plain = gym.make(spec.plain_id).unwrapped
    assert isinstance(plain, MujocoFetchEnv)
    rng = np.random.default_rng(0)
    out: dict[str, float] = {}
    # both driven through the stock MujocoFetchEnv interface (untyped: Any to mypy)
    envs: tuple[tuple[str, MujocoFetchEnv], ...] = (("obstacle", obst), ("plain", plain))
    for label, env in envs:
        env.reset(seed=1)
        ncon = []
        for _ in range(100):
            env.step(rng.uniform(-1, 1, 4))
            ncon.append(env.data.ncon)
        out[f"{label}/contacts"] = float(np.mean(ncon))
        m, d = env.model, env.data
        # the cast only states the lambda's type: mypy cannot infer lambdas with defaults (python/mypy#15459)
        substeps = cast(Callable[[], Any], lambda m=m, d=d: mujoco.mj_step(m, d, nstep=20))
        out[f"{label}/physics_us"] = per_call(substeps, n)
        out[f"{label}/obs_us"] = per_call(env._get_obs, n)
    gid = mujoco.mj_name2id(obst.model, mujoco.mjtObj.mjOBJ_GEOM, "obstacle0")
    contype, conaff = int(obst.model.geom_contype[gid]), int(obst.model.geom_conaffinity[gid])
    static = {0} | {b for b in range(obst.model.nbody) if obst.model.body_weldid[b] == 0}
    pairs = sum(
        1
        for g in range(obst.model.ngeom)
        if g != gid
        and obst.model.geom_bodyid[g] not in static
        and (obst.model.geom_contype[g] & conaff or contype & obst.model.geom_conaffinity[g])
    )
    out["obstacle/candidate_pairs"] = float(pairs)
    obst.model.geom_contype[gid] = obst.model.geom_conaffinity[gid] = 0
    out["obstacle/physics_no_obstacle_collision_us"] = per_call(
        lambda: mujoco.mj_step(obst.model, obst.data, nstep=20), n
    )
    obst.model.geom_contype[gid], obst.model.geom_conaffinity[gid] = contype, conaff
    o = obst._get_obs()
    out["obstacle/cost_us"] = per_call(
        lambda: obst.compute_cost(o["achieved_goal"], o["desired_goal"], obst.obstacle_pos), n
    )
    obst.close()
    plain.close()
    return out


def main() -> None:
    """Print the speed table and the profile."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--blocks", type=int, default=15, help="pairs of interleaved blocks per task")
    parser.add_argument("--block-steps", type=int, default=500, help="steps per block")
    parser.add_argument("--profile-calls", type=int, default=300, help="calls per profiled part")
    parser.add_argument("--tasks", default=",".join(TASKS), help="comma-separated task names")
    args = parser.parse_args()
    names = [rbsl_lab.envs.get_task(t).name for t in args.tasks.split(",")]

    print(f"{'task':<22}{'obstacle steps/s':>18}{'plain steps/s':>15}{'ratio (median)':>16}{'min':>7}{'max':>7}")
    for name in names:
        spec = TASKS[name]
        obst = rbsl_lab.envs.make(name)
        plain = gym.make(spec.plain_id)
        actions = np.random.default_rng(0).uniform(-1, 1, (args.block_steps, 4)).astype(np.float32)
        run_block(obst, actions[:50], 0)  # warm up both
        run_block(plain, actions[:50], 0)
        ratios, fast, slow = [], [], []
        for b in range(args.blocks):
            t_obst = run_block(obst, actions, 1000 * b)
            t_plain = run_block(plain, actions, 1000 * b)
            ratios.append(t_plain / t_obst)
            fast.append(args.block_steps / t_obst)
            slow.append(args.block_steps / t_plain)
        print(
            f"{spec.title:<22}{statistics.median(fast):>18.0f}{statistics.median(slow):>15.0f}"
            f"{statistics.median(ratios):>16.3f}{min(ratios):>7.2f}{max(ratios):>7.2f}"
        )
        obst.close()
        plain.close()

    print("\nprofile (microseconds per call; contacts per step):")
    header = (
        f"{'task':<22}{'physics':>9}{'(plain)':>9}{'no-obst-coll':>14}{'obs':>7}{'(plain)':>9}"
        f"{'cost':>7}{'contacts':>10}{'(plain)':>9}{'obst pairs':>12}"
    )
    print(header)
    for name in names:
        p = profile(name, args.profile_calls)
        print(
            f"{TASKS[name].title:<22}{p['obstacle/physics_us']:>9.0f}{p['plain/physics_us']:>9.0f}"
            f"{p['obstacle/physics_no_obstacle_collision_us']:>14.0f}{p['obstacle/obs_us']:>7.0f}"
            f"{p['plain/obs_us']:>9.0f}{p['obstacle/cost_us']:>7.0f}{p['obstacle/contacts']:>10.1f}"
            f"{p['plain/contacts']:>9.1f}{p['obstacle/candidate_pairs']:>12.0f}"
        )
    print(
        "\nphysics: 20 substeps; no-obst-coll: the same with the obstacle's collisions switched off "
        "(physics - no-obst-coll = price of its collision pairs); obs: _get_obs; cost: compute_cost."
    )


if __name__ == "__main__":
    main()
