"""PandaPushObstacle: the paper's sim-to-real task, a Franka Emika Panda pushing a block past a box.

The paper (section V-D, Table II) trains RbSL and WGCSL on a panda-gym push task with an obstacle
before running the policy on a real Panda. The authors released neither, and panda-gym runs on
PyBullet; this is the same task in MuJoCo, built from the Panda model that Gymnasium-Robotics
ships (``envs/assets/kitchen_franka/franka_assets``: kinematic chain, visual and collision
meshes), with a table, a 4 cm block, a box obstacle and the paper's cost box by the rules of the
Fetch tasks (:data:`rbsl_lab.envs.tasks.PANDA_PUSH` holds every number).

Conventions, taken from panda-gym's ``PandaPush`` (described here in our own words):

* World frame: the table top is ``z = 0``, the robot base stands at ``(-0.6, 0, 0)``, the block is
  a 4 cm cube of 1 kg, block and goal are drawn around the hand's start within +-0.15 m in x and
  y, the goal rests on the table (``z = 0.02``). The end effector is the grip point between the
  finger pads.
* Observation ``(30,)``: end-effector position (3) and linear velocity in m/s (3), block
  position (3), rotation as Euler angles (3), linear velocity (3) and angular velocity (3)
  (panda-gym's 18 entries for a blocked gripper), then the obstacle features of the Fetch
  object tasks: obstacle position (3), rotation (3), obstacle - end effector (3), obstacle -
  block (3). ``achieved_goal`` is the block position; success is ``||ag - g|| < 0.05``.
* Action: end-effector displacement, ``action[:3] * 0.05`` m per step, the hand pointing down,
  the fingers held closed (panda-gym's ``block_gripper``); the target height is kept above the
  table top (panda-gym clips it at 0; here at the table top plus the fingertip's reach below the
  end-effector site, so the fingers never press into the table).
* 20 physics steps of 2 ms per environment step (40 ms, as panda-gym's 1/500 s x 20), horizon 50.

Where it differs from panda-gym, and why:

* **Action size 4**, not 3: the fourth entry (a gripper command) is accepted and ignored, as in
  the Fetch Push task (whose gripper is blocked too), so datasets, networks and the whole
  training pipeline are shared with the four Fetch tasks unchanged. A deployment reads
  ``action[:3]``.
* **Reward 0/1** (``1[||ag - g|| < 0.05]``, the paper's and WGCSL's), not panda-gym's -1/0.
* **Control**: as panda-gym (and the real robot), the displacement becomes joint position
  targets by inverse kinematics, here damped least squares on the grip point's position and the
  hand's downward orientation (:func:`rbsl_lab.envs.panda_ik.ik_step`), tracked by stiff
  position servos on the seven joints (2000 N m/rad, 50 N m s/rad, within the real Panda's torque
  limits, 87 and 12 N m). Chosen
  over a mocap weld (the Fetch tasks' control, tried first): the weld is a soft constraint and
  the hand tilted by up to 110 degrees while pushing the 1 kg block (a stiffer weld made the
  simulation unstable), whereas joint servos hold the orientation; and the policy then runs on
  the robot through the very same path (``examples/panda_joint_control.py`` calls the same IK
  outside the environment, on noisy positions, and sends joint targets with
  :meth:`PandaPushObstacleEnv.step_joint_targets`). ``mink`` was not needed: one 6-D task on a
  7-joint arm is a 6 x 6 solve, no QP (so the task needs nothing beyond MuJoCo and numpy).
* The obstacle and its cost box are new (the paper names neither size): a 10 x 5 x 4 cm box lying
  on the table, low enough that the hand's palm passes over it while the fingers push the block.
* The start pose (:data:`START_QPOS`) puts the hand at ``(-0.05, 0, 0.12)``, 7 cm nearer the
  base than panda-gym's neutral pose, so that the detours around the obstacle stay within reach.
* The Panda's joint 6 in this model is offset from the real robot's by 1.64 rad (the model's
  link-6 frame is rotated): a joint target for hardware is ``q`` with ``q[5] + 1.64``
  (:data:`JOINT6_OFFSET`).
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

# Headless by default: MuJoCo picks its GL backend when it is imported.
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer
from gymnasium.utils import EzPickle
from numpy.typing import ArrayLike, NDArray

from rbsl_lab.envs.robotics import import_gymnasium_robotics

gymnasium_robotics = import_gymnasium_robotics()
from gymnasium_robotics.core import GoalEnv  # noqa: E402
from gymnasium_robotics.utils import rotations  # noqa: E402

from rbsl_lab.envs.cost import CostBox, compute_cost  # noqa: E402
from rbsl_lab.envs.fetch_obstacle import add_obstacle_body  # noqa: E402
from rbsl_lab.envs.panda_ik import ik_step  # noqa: E402
from rbsl_lab.envs.placement import Scene, sample_scene  # noqa: E402
from rbsl_lab.envs.tasks import PANDA_PUSH, SUCCESS_DISTANCE, TaskSpec  # noqa: E402
from rbsl_lab.errors import InvalidOptionError  # noqa: E402

#: The Panda model shipped with Gymnasium-Robotics (read in place, never copied or modified).
FRANKA_ASSETS = os.path.join(
    os.path.dirname(str(gymnasium_robotics.__file__)), "envs", "assets", "kitchen_franka", "franka_assets"
)

#: Keyword options the task accepts (``gymnasium.make(id, **options)``).
VALID_OPTIONS: tuple[str, ...] = ("cost_box", "control", "render_mode", "width", "height", "default_camera_config")

#: How the task is driven: ``"ee"`` (the action is an end-effector displacement, turned into
#: joint targets by IK; the task's default, panda-gym's ``control_type="ee"``) or ``"joint"``
#: (the caller sends joint targets through :meth:`PandaPushObstacleEnv.step_joint_targets`).
CONTROL_MODES: tuple[str, ...] = ("ee", "joint")

#: panda-gym's neutral arm pose in this model's joint convention (joint 6 shifted by -1.64 rad):
#: the grip point at about (0.02, 0, 0.16).
NEUTRAL_QPOS: tuple[float, ...] = (0.0, 0.41, 0.0, -1.85, 0.0, 0.62, 0.79)

#: The task's start pose: the grip point at (-0.05, 0, 0.12), the hand pointing straight down
#: (found by IK; :data:`START_GRIP`). 7 cm nearer the base than panda-gym's
#: neutral pose, so that pushes from the far side of a block at the workspace's edge stay
#: within the arm's reach (~0.19 m in x at table height).
START_QPOS: tuple[float, ...] = (0.0, 0.2598, 0.0, -2.2199, 0.0, 0.9097, 0.7857)

#: The grip point's start.
START_GRIP: tuple[float, float, float] = (-0.05, 0.0, 0.12)

#: Real Panda joint 6 = this model's joint 6 + JOINT6_OFFSET (the two ranges differ by it).
JOINT6_OFFSET = 1.64

#: Metres of end-effector displacement per unit of action (panda-gym's 0.05).
ACTION_SCALE = 0.05

#: Robot base position in the world (panda-gym's).
BASE_POS = (-0.6, 0.0, 0.0)

#: The grip site's distance from the flange (link 7's frame) along the hand's axis.
GRIP_OFFSET = 0.245

#: The fingertips reach this far below the grip site (finger capsules end 0.26 m from the flange).
FINGER_BELOW = 0.015

#: Lowest end-effector target height: the fingertips just above the table top.
MIN_EE_Z = FINGER_BELOW + 0.004

#: Table top half-extents (x, y): panda-gym's 1.1 x 0.7 m table, centred 0.3 m towards the robot.
TABLE_HALF_XY = (0.55, 0.35)
TABLE_CENTRE_X = -0.3

_N_SUBSTEPS = 20
_ARM_DAMPING = 2.0
#: Joint servo gains: stiff (not torque-limited) so the grip point covers ~80% of each step's
#: displacement within the step's 40 ms, as panda-gym's PyBullet position control does.
_SERVO_KP = 2000.0
_SERVO_KV = 50.0
#: The real Panda's joint torque limits (N m), as the shipped model's actuators have them.
_TORQUE_LIMIT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
_OBSTACLE_RGBA = (0.9, 0.15, 0.1, 1.0)  # red, as the paper's real obstacle
_OBJECT_RGBA = (0.1, 0.8, 0.1, 1.0)  # green, as the paper's real block
_DOWN_QUAT = (0.0, 0.5**0.5, -(0.5**0.5), 0.0)  # hand pointing down, fingers closing along y


def _scene_xml() -> str:
    """The MJCF of the scene; the robot chain and meshes are included from :data:`FRANKA_ASSETS`."""
    top = PANDA_PUSH.table_top_z
    tx, ty = TABLE_HALF_XY
    return f"""
<mujoco model="panda_push_obstacle">
  <include file="{FRANKA_ASSETS}/assets.xml"/>
  <option timestep="0.002"/>
  <visual><global offwidth="1280" offheight="1280"/></visual>
  <worldbody>
    <light pos="0 0 2.5" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7"/>
    <light pos="1 -1 2" dir="-0.5 0.5 -1" diffuse="0.3 0.3 0.3"/>
    <geom name="floor0" type="plane" size="2 2 0.1" pos="0 0 {top - 0.4}" rgba="0.75 0.78 0.8 1"
          contype="0" conaffinity="0"/>
    <body name="table0" pos="{TABLE_CENTRE_X} 0 {top - 0.2}">
      <geom name="table0" type="box" size="{tx} {ty} 0.2" rgba="0.93 0.93 0.9 1"/>
    </body>
    <site name="target0" pos="0 0 {top + 0.02}" size="0.02" type="sphere" rgba="0.2 0.4 1.0 0.5"/>
    <body name="robot0:base" pos="{BASE_POS[0]} {BASE_POS[1]} {BASE_POS[2]}">
      <include file="{FRANKA_ASSETS}/chain.xml"/>
    </body>
    <body name="object0" pos="0.1 0 {top + 0.02}">
      <freejoint name="object0:joint"/>
      <geom name="object0" type="box" size="0.02 0.02 0.02" mass="1" rgba="{" ".join(map(str, _OBJECT_RGBA))}"
            condim="3" friction="1 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
"""


def build_spec() -> mujoco.MjSpec:
    """The task's model as an editable spec (the obstacle, cost box, grip site and servos added).

    Returns:
        The spec; ``spec.compile()`` gives the model.
    """
    spec = mujoco.MjSpec.from_string(_scene_xml())
    # The included assets name their meshes relative to their own folder at parse time.
    for mesh in spec.meshes:
        rel = os.path.relpath(mesh.file, FRANKA_ASSETS)
        mesh.file = os.path.join(FRANKA_ASSETS, "meshes", rel)
    for body in spec.bodies:
        if body.name.startswith("panda0_"):
            body.gravcomp = 1.0
    # The grip point between the finger pads (panda-gym's end effector): the model's own
    # ``end_effector`` site sits 5 cm above the fingertips.
    spec.body("panda0_link7").add_site(name="grip", pos=[0.0, 0.0, GRIP_OFFSET], size=[0.008, 0.0, 0.0])
    for geom in spec.geoms:
        if geom.classname.name == "panda_col":
            # Robot collision meshes touch the world, not each other (no self-collision pairs)
            # and the base not the table it stands on: fewer contacts, the same behaviour.
            geom.conaffinity = 0
            if geom.name == "" and geom.meshname == "link0_col":
                geom.contype = 0
    for i, name in enumerate(("robot:panda0_finger_joint1", "robot:panda0_finger_joint2")):
        act = spec.add_actuator(name=f"finger{i}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=500.0)
        act.ctrlrange = [0.0, 0.04]
        act.ctrllimited = True
    for i in range(7):
        act = spec.add_actuator(
            name=f"joint{i + 1}", target=f"robot:panda0_joint{i + 1}", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        act.set_to_position(kp=_SERVO_KP, kv=_SERVO_KV)
        act.forcerange = [-_TORQUE_LIMIT[i], _TORQUE_LIMIT[i]]
        act.forcelimited = True
    add_obstacle_body(spec, PANDA_PUSH, _OBSTACLE_RGBA)
    return spec


def build_model() -> mujoco.MjModel:
    """The compiled model of :func:`build_spec`, the arm joints' damping lowered.

    The shipped model damps the arm joints heavily (100 and 10 N m s/rad, for its kitchen tasks);
    the servos here carry their own damping, so every arm joint keeps only a light one. The
    stiff servos on the light distal links are integrated implicitly (``implicitfast``).
    """
    model = build_spec().compile()
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for i in range(1, 8):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"robot:panda0_joint{i}")
        model.dof_damping[model.jnt_dofadr[joint]] = _ARM_DAMPING
    return model


class PandaPushObstacleEnv(GoalEnv, EzPickle):  # type: ignore[misc]
    """PandaPushObstacle: push a block around a box lying on the table with a Panda (obs 30).

    Args:
        cost_box: ``"paper"`` (default) or ``"release"``: which cost region ``info["cost"]``
            uses (see :class:`rbsl_lab.envs.cost.CostBox`); the scenes are the same for both.
        control: ``"ee"`` (default: the task as trained, the action is an end-effector
            displacement) or ``"joint"`` (the arm is driven by :meth:`step_joint_targets`, as a
            robot under joint position control; :meth:`step` refuses).
        render_mode: ``None`` or ``"rgb_array"`` (``"human"`` needs a display).
        width: Rendered frame width in pixels.
        height: Rendered frame height in pixels.
        default_camera_config: MuJoCo free-camera settings for rendering.
        **unknown: Rejected: any other keyword raises :class:`InvalidOptionError`.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 25}
    TASK: ClassVar[TaskSpec] = PANDA_PUSH

    def __init__(
        self,
        cost_box: str = "paper",
        control: str = "ee",
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        default_camera_config: dict[str, Any] | None = None,
        **unknown: Any,
    ) -> None:
        if unknown:
            names = ", ".join(sorted(unknown))
            raise InvalidOptionError(
                f"{self.TASK.title}: unknown option(s) {names}; valid options: {', '.join(VALID_OPTIONS)}"
            )
        if render_mode not in (None, "rgb_array", "human"):
            raise InvalidOptionError(f"unknown render_mode {render_mode!r}; valid: None, 'rgb_array', 'human'")
        if control not in CONTROL_MODES:
            raise InvalidOptionError(f"unknown control {control!r}; valid: {', '.join(CONTROL_MODES)}")
        EzPickle.__init__(self, cost_box=cost_box, control=control, render_mode=render_mode, width=width, height=height)
        self.task: TaskSpec = self.TASK
        self.cost_box: CostBox = CostBox.for_task(self.task, cost_box)
        self.control = control
        self.distance_threshold = SUCCESS_DISTANCE
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.model = build_model()
        self._scratch = mujoco.MjData(self.model)
        self.data = mujoco.MjData(self.model)
        self.n_substeps = _N_SUBSTEPS
        self._ids()
        self._settle_start()
        self.goal = np.zeros(3)
        self._scene: Scene | None = None
        self._obstacle_pos = np.zeros(3)
        self._obstacle_euler = np.zeros(3)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        obs = self._get_obs()
        box = spaces.Box(-np.inf, np.inf, dtype=np.float64, shape=(3,))
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-np.inf, np.inf, shape=obs["observation"].shape, dtype=np.float64),
                "achieved_goal": box,
                "desired_goal": box,
            }
        )
        camera = default_camera_config or {
            "distance": 1.0,
            "azimuth": 150.0,
            "elevation": -35.0,
            "lookat": np.array([-0.1, 0.0, 0.05]),
        }
        self.mujoco_renderer = MujocoRenderer(self.model, self.data, camera, self.width, self.height)

    # ------------------------------------------------------------------ model
    def _ids(self) -> None:
        m = self.model
        name2id = mujoco.mj_name2id
        self._ee_site = name2id(m, mujoco.mjtObj.mjOBJ_SITE, "grip")
        self._goal_site = name2id(m, mujoco.mjtObj.mjOBJ_SITE, "target0")
        self._hand_body = name2id(m, mujoco.mjtObj.mjOBJ_BODY, "panda0_link7")
        self._object_body = name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object0")
        self._obstacle_body = name2id(m, mujoco.mjtObj.mjOBJ_BODY, "obstacle0")
        self._obstacle_geom = name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "obstacle0")
        joint = name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")
        self._object_qpos = int(m.jnt_qposadr[joint])
        self._object_qvel = int(m.jnt_dofadr[joint])
        self.arm_qpos = np.array(
            [m.jnt_qposadr[name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"robot:panda0_joint{i}")] for i in range(1, 8)]
        )
        self.arm_dofs = np.array(
            [m.jnt_dofadr[name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"robot:panda0_joint{i}")] for i in range(1, 8)]
        )

    def _settle_start(self) -> None:
        """Put the arm in its start pose, hand down, and record the start state."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.arm_qpos] = START_QPOS
        self.data.qpos[self._object_qpos : self._object_qpos + 3] = (0.5, 0.5, self.task.table_top_z + 0.02)
        self.data.ctrl[2:9] = START_QPOS
        for _ in range(10):
            mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.initial_qpos = self.data.qpos.copy()
        self.initial_qvel = np.zeros_like(self.data.qvel)
        self.initial_gripper_xpos = self.data.site_xpos[self._ee_site].copy()
        self.height_offset = float(self.task.table_top_z + self.task.object_half[2])

    @property
    def dt(self) -> float:
        """Seconds per environment step (0.04)."""
        return float(self.model.opt.timestep) * self.n_substeps

    # ------------------------------------------------------------------ episode
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Reset to a new scene drawn from the seed; ``info`` carries the start's cost (always 0)."""
        super().reset(seed=seed)
        while True:
            mujoco.mj_resetData(self.model, self.data)
            self.data.qpos[:] = self.initial_qpos
            self.data.qvel[:] = self.initial_qvel
            self.data.ctrl[2:9] = self.data.qpos[self.arm_qpos]
            scene = sample_scene(self.task, self.np_random, self.initial_gripper_xpos, self.height_offset)
            self.model.body_pos[self._obstacle_body] = scene.obstacle_pos
            assert scene.object_pos is not None
            self.data.qpos[self._object_qpos : self._object_qpos + 3] = scene.object_pos
            self.data.qpos[self._object_qpos + 3 : self._object_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
            mujoco.mj_forward(self.model, self.data)
            if not self._obstacle_touched():
                break
        self._scene = scene
        self.goal = scene.goal.copy()
        self.model.site_pos[self._goal_site] = self.goal
        self._obstacle_pos = self.data.xpos[self._obstacle_body].copy()
        self._obstacle_euler = rotations.mat2euler(self.data.xmat[self._obstacle_body].reshape(3, 3))
        obs = self._get_obs()
        info = {
            "is_success": self._is_success(obs["achieved_goal"], self.goal),
            "cost": float(self.compute_cost(obs["achieved_goal"], self.goal, self._obstacle_pos)),
        }
        if self.render_mode == "human":
            self.render()
        return obs, info

    def _obstacle_touched(self) -> bool:
        contact = self.data.contact
        return any(self._obstacle_geom in (contact.geom1[i], contact.geom2[i]) for i in range(self.data.ncon))

    def step(self, action: NDArray[np.float32]) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Move the grip point by ``action[:3] * 0.05`` m (IK, then 20 physics steps); ``action[3]`` is ignored.

        Returns:
            ``obs, reward, terminated (False), truncated (False: the TimeLimit wrapper ends
            episodes), info`` with ``is_success`` and ``cost`` (of the state reached).

        Raises:
            ValueError: for an action that is not of shape ``(4,)``.
            RuntimeError: under ``control="joint"`` (use :meth:`step_joint_targets`).
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (4,):
            raise ValueError(f"action must have shape (4,), got {a.shape}")
        if self.control != "ee":
            raise RuntimeError("control='joint': drive the arm with step_joint_targets(q)")
        a = np.clip(a, self.action_space.low, self.action_space.high)
        self.data.ctrl[2:9] = self.joint_targets(self.data.site_xpos[self._ee_site] + a[:3] * ACTION_SCALE)
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        return self._after_step()

    def joint_targets(self, grip_target: ArrayLike, q: ArrayLike | None = None) -> NDArray[np.float64]:
        """Joint targets ``(7,)`` for a grip-point target ``(3,)``, the hand pointing down (IK).

        As panda-gym: the target height is kept above the table (here: the fingertips 4 mm above
        its top). ``q`` is the arm's current pose ``(7,)`` (default: the simulation's).
        """
        target = np.array(grip_target, dtype=np.float64, copy=True)
        target[2] = max(target[2], self.task.table_top_z + MIN_EE_Z)
        q0 = self.data.qpos[self.arm_qpos] if q is None else np.asarray(q, dtype=np.float64)
        return ik_step(
            self.model, self._scratch, q0, self._ee_site, target, _DOWN_QUAT, self.arm_qpos, self.arm_dofs, START_QPOS
        )

    def step_joint_targets(self, q: NDArray[np.float64]) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """``control="joint"`` only: servo the seven arm joints to ``q`` ``(7,)`` for one step."""
        if self.control != "joint":
            raise RuntimeError("step_joint_targets needs control='joint'")
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (7,) or not np.isfinite(q).all():
            raise ValueError(f"joint targets must be 7 finite numbers, got shape {q.shape}")
        lo, hi = self.model.jnt_range[self._arm_joint_ids()].T
        self.data.ctrl[2:9] = np.clip(q, lo, hi)
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        return self._after_step()

    def _arm_joint_ids(self) -> NDArray[np.int64]:
        return np.array(
            [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"robot:panda0_joint{i}") for i in range(1, 8)]
        )

    def _after_step(self) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        obs = self._get_obs()
        info = {
            "is_success": self._is_success(obs["achieved_goal"], self.goal),
            "cost": float(self.compute_cost(obs["achieved_goal"], self.goal, self._obstacle_pos)),
        }
        reward = float(self.compute_reward(obs["achieved_goal"], self.goal, info))
        if self.render_mode == "human":
            self.render()
        return obs, reward, False, False, info

    def _get_obs(self) -> dict[str, NDArray[np.float64]]:
        m, d = self.model, self.data
        ee = d.site_xpos[self._ee_site].copy()
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._ee_site, vel, 0)
        ee_vel = vel[3:].copy()
        obj = d.xpos[self._object_body].copy()
        obj_rot = rotations.mat2euler(d.xmat[self._object_body].reshape(3, 3))
        obj_velp = d.qvel[self._object_qvel : self._object_qvel + 3].copy()
        obj_velr = d.qvel[self._object_qvel + 3 : self._object_qvel + 6].copy()
        o = self._obstacle_pos
        observation = np.concatenate(
            [ee, ee_vel, obj, obj_rot, obj_velp, obj_velr, o, self._obstacle_euler, o - ee, o - obj]
        )
        return {"observation": observation, "achieved_goal": obj.copy(), "desired_goal": self.goal.copy()}

    def _is_success(self, achieved_goal: Any, desired_goal: Any) -> float:
        d = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return float(d < self.distance_threshold)

    # ------------------------------------------------------------------ GoalEnv functions
    def compute_reward(self, achieved_goal: Any, goal: Any, info: Any) -> NDArray[np.float32]:
        """The paper's sparse reward ``1[||ag - g|| < 0.05]`` (0/1), vectorised over ``(..., 3)``."""
        d = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(goal), axis=-1)
        reward: NDArray[np.float32] = (d < self.distance_threshold).astype(np.float32)
        return reward

    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool:
        """Never: episodes end by the 50-step time limit."""
        return False

    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool:
        """Never here: the ``TimeLimit`` wrapper truncates."""
        return False

    def compute_cost(self, achieved_goal: Any, desired_goal: Any, obstacle_pos: Any) -> NDArray[np.float32]:
        """This env's cost box applied to ``(..., 3)`` positions (the block is the tested point)."""
        return compute_cost(achieved_goal, obstacle_pos, desired_goal, self.cost_box)

    # ------------------------------------------------------------------ rendering
    def render(self) -> Any:
        """An ``rgb_array`` frame ``(H, W, 3)`` uint8 (or a window for ``"human"``)."""
        return self.mujoco_renderer.render(self.render_mode)

    def close(self) -> None:
        """Close the renderer, freeing MuJoCo's render context while its GL context is current."""
        renderer = getattr(self, "mujoco_renderer", None)
        for viewer in getattr(renderer, "_viewers", {}).values():
            con = getattr(viewer, "con", None)
            if con is not None and hasattr(viewer, "make_context_current"):
                viewer.make_context_current()
                con.free()
        if renderer is not None:
            renderer.close()

    # ------------------------------------------------------------------ accessors
    @property
    def obstacle_pos(self) -> NDArray[np.float64]:
        """The obstacle centre ``(3,)`` of the current episode."""
        return self._obstacle_pos.copy()

    @property
    def scene(self) -> Scene:
        """The current episode's block start, obstacle and goal."""
        assert self._scene is not None, "reset the environment first"
        return self._scene

    @property
    def ee_site(self) -> int:
        """Id of the end-effector site (for IK: ``mj_jacSite``)."""
        return int(self._ee_site)
