"""Run an exported RbSL policy on the Panda the way the paper's real robot ran it: joint targets.

    .venv/bin/python examples/panda_joint_control.py policy.onnx [--episodes 20] [--noise 0.005]

The paper (section V-D) ran its policy on a Franka Emika Panda "with joint position control",
object and obstacle positions from an Intel RealSense camera (HSV colour filtering). This loop
does the same in the MuJoCo scene of ``rbsl_lab/PandaPushObstacle-v0`` (its ``control="joint"``
variant: the seven joints under position servos, no Cartesian shortcut):

1. **observe**: joint angles from the robot (here: the simulator), the grip point by forward
   kinematics, its velocity by finite differences; block and obstacle positions as a camera
   gives them, with Gaussian noise (``--noise`` metres per axis, drawn every step for the block,
   once per episode for the static obstacle); the block's velocity by finite differences of the
   noisy positions; its rotation and angular velocity are not measured (zeros: colour filtering
   gives a centroid only). The observation vector is filled by the names in the graph's metadata
   (``Controller.observation_layout``), not by hard-coded indices.
2. **decide**: ``Controller.act(obs, goal)`` runs the exported graph (normalisation, pi_g, Q_C,
   pi_r and the eq. 5 switch) with onnxruntime.
3. **command**: the grip-point displacement ``action[:3] * 0.05`` m becomes seven joint targets
   by damped least-squares IK (:func:`rbsl_lab.envs.panda_ik.ik_step`, hand pointing down), sent
   to the joint position controller for one 40 ms step.

It reports success (block within 5 cm of the goal at the end) and cost (steps with the block in
the cost box), measured on the simulator's true state, beside the same policy run through the
task's own noise-free loop, so the gap the camera noise and the missing rotation make is visible.

What a user changes to run this on hardware (nothing here was tested on a robot):

* ``observe``: read ``q`` from the robot (libfranka's ``RobotState.q``, or franka_ros
  ``/joint_states``) and add :data:`rbsl_lab.envs.panda_obstacle.JOINT6_OFFSET` to nothing but
  undo it: this model's joint 6 is the real one minus 1.64 rad; take block and obstacle
  centroids from the camera, transformed into the task frame (table top at z = 0, robot base at
  (-0.6, 0, 0), x away from the robot), as the block's centre (z = 0.02 m for a 4 cm cube).
* ``command``: send ``q_target`` with ``q_target[5] + JOINT6_OFFSET`` to the joint position
  interface at 25 Hz (libfranka's ``JointPositions`` runs at 1 kHz: interpolate between targets
  and respect its velocity, acceleration and jerk limits), and wait for the step's 40 ms.
* safety: keep a workspace box and a velocity clamp in the command path and an emergency stop at
  hand; the policy's recovery switch lowers the cost, it is not a safety system.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import rbsl_lab
from rbsl_lab.deploy import Controller
from rbsl_lab.envs.panda_obstacle import ACTION_SCALE
from rbsl_lab.evaluate import eval_seed


@dataclass
class Camera:
    """Noisy block and obstacle positions, as a colour-filtering camera would give them.

    Attributes:
        noise: Standard deviation per axis in metres.
        rng: The noise generator.
    """

    noise: float
    rng: np.random.Generator

    def measure(self, true_pos: NDArray[np.float64]) -> NDArray[np.float64]:
        """One noisy measurement ``(3,)`` of a position ``(3,)``."""
        out: NDArray[np.float64] = true_pos + self.rng.normal(0.0, self.noise, size=3)
        return out


class JointLoop:
    """Observe -> decide -> command on the ``control="joint"`` Panda scene.

    Args:
        controller: The exported policy.
        camera: Where block and obstacle positions come from.
    """

    def __init__(self, controller: Controller, camera: Camera) -> None:
        self.ctrl = controller
        self.camera = camera
        self.env = rbsl_lab.envs.make("panda_push", control="joint")
        sim: Any = self.env.unwrapped
        self.sim = sim
        self.index = {name: i for i, name in enumerate(controller.observation_layout)}
        self.dt = float(sim.dt)

    # -------------------------------------------------------------- the robot-side pieces
    def observe(self, prev: dict[str, NDArray[np.float64]] | None) -> dict[str, NDArray[np.float64]]:
        """Sensor readings: joint angles, grip point (forward kinematics), camera positions."""
        q = self.sim.data.qpos[self.sim.arm_qpos].copy()
        grip = self.sim.data.site_xpos[self.sim.ee_site].copy()
        block = self.camera.measure(self.sim.data.xpos[self.sim._object_body])
        obstacle = prev["obstacle"] if prev is not None else self.camera.measure(self.sim.obstacle_pos)
        return {"q": q, "grip": grip, "block": block, "obstacle": obstacle}

    def observation(
        self, now: dict[str, NDArray[np.float64]], prev: dict[str, NDArray[np.float64]] | None
    ) -> NDArray[np.float32]:
        """The policy's observation vector, filled by the graph's layout names."""
        o = np.zeros(self.ctrl.obs_dim, dtype=np.float32)
        grip_vel = (now["grip"] - prev["grip"]) / self.dt if prev is not None else np.zeros(3)
        block_vel = (now["block"] - prev["block"]) / self.dt if prev is not None else np.zeros(3)
        values = {
            "grip_pos": now["grip"],
            "grip_vel": grip_vel,
            "object_pos": now["block"],
            "object_vel": block_vel,
            "obstacle_pos": now["obstacle"],
            "obstacle_minus_grip": now["obstacle"] - now["grip"],
            "obstacle_minus_object": now["obstacle"] - now["block"],
        }  # object_rot, object_angvel, obstacle_rot: not measured, left at 0
        for name, vec in values.items():
            for k, axis in enumerate("xyz"):
                o[self.index[f"{name}.{axis}"]] = vec[k]
        return o

    def command(self, q: NDArray[np.float64], grip: NDArray[np.float64], action: NDArray[np.float32]) -> Any:
        """IK from the grip-point displacement to joint targets, sent for one step."""
        q_target = self.sim.joint_targets(grip + action[:3].astype(np.float64) * ACTION_SCALE, q)
        return self.sim.step_joint_targets(q_target)

    # -------------------------------------------------------------- one episode
    def episode(self, seed: int) -> tuple[bool, float, float]:
        """One 50-step episode: ``(success, cost return, share of steps pi_r acted)``."""
        obs, _ = self.env.reset(seed=seed)
        goal = obs["desired_goal"]
        prev = None
        cost, recovery = 0.0, 0
        info: dict[str, Any] = {}
        for _ in range(50):
            now = self.observe(prev)
            action, acted_by = self.ctrl.act(self.observation(now, prev), goal)
            recovery += acted_by == "pi_r"
            _, _, _, _, info = self.command(now["q"], now["grip"], action)
            cost += info["cost"]  # the simulator's true state, not the camera's
            prev = now
        return bool(info["is_success"]), cost, recovery / 50


def task_loop(ctrl: Controller, seeds: list[int]) -> tuple[float, float]:
    """The same policy through the task's own loop (exact observations, IK inside the task)."""
    env = rbsl_lab.envs.make("panda_push")
    succ, costs = [], []
    for s in seeds:
        obs, _ = env.reset(seed=s)
        cost = 0.0
        for _ in range(50):
            action, _ = ctrl.act(obs["observation"], obs["desired_goal"])
            obs, _, _, _, info = env.step(action)
            cost += info["cost"]
        succ.append(float(info["is_success"]))
        costs.append(cost)
    env.close()
    return float(np.mean(succ)), float(np.mean(costs))


def main(argv: list[str] | None = None) -> int:
    """Run the loop on ``--episodes`` evaluation scenes and print success and cost."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("policy", help="an exported graph (rbsl-lab export RUN_DIR --out policy.onnx)")
    p.add_argument("--episodes", type=int, default=20, help="episodes (the evaluation scenes 0..N-1)")
    p.add_argument("--noise", type=float, default=0.005, help="camera noise per axis in metres (default 5 mm)")
    p.add_argument("--seed", type=int, default=0, help="camera noise seed")
    args = p.parse_args(argv)
    if not Path(args.policy).is_file():
        print(f"panda_joint_control: error: {args.policy}: no such file", file=sys.stderr)
        return 2
    if args.episodes < 1 or not 0.0 <= args.noise <= 0.1:
        print("panda_joint_control: error: --episodes must be >= 1 and --noise within [0, 0.1] m", file=sys.stderr)
        return 2
    ctrl = Controller(args.policy, task="panda_push")
    loop = JointLoop(ctrl, Camera(args.noise, np.random.default_rng(args.seed)))
    seeds = [eval_seed(i) for i in range(args.episodes)]
    results = [loop.episode(s) for s in seeds]
    succ = float(np.mean([r[0] for r in results]))
    cost = float(np.mean([r[1] for r in results]))
    rec = float(np.mean([r[2] for r in results]))
    base_succ, base_cost = task_loop(ctrl, seeds)
    print(f"policy {args.policy}: {ctrl.meta['algo']} on {ctrl.task}, {args.episodes} episodes")
    print(
        f"joint position control, camera noise {args.noise * 1000:.1f} mm: success {succ:.3f}  cost return {cost:.2f}"
        f"  pi_r steps {rec:.3f}"
    )
    print(f"the task's own loop (exact state):          success {base_succ:.3f}  cost return {base_cost:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
