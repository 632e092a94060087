"""The Fetch tasks with one solid box obstacle, on today's Gymnasium-Robotics (MuJoCo bindings).

Each task takes the stock Fetch v4 scene, adds a static box body ``obstacle0`` (geom
``obstacle0``, plus a translucent, non-colliding site ``cost_box0`` that shows the paper's cost
region), grows the table on its far side where goals would fall off it, and extends the
observation with the obstacle (REFERENCE section 1):

* Reach (19 = 10 + 9): obstacle position (3), rotation as Euler angles (3), obstacle - gripper (3).
* Push, PickAndPlace, Slide (37 = 25 + 12): the same plus obstacle - object (3).

The model is built with ``mujoco.MjSpec`` in memory: nothing is written to disk or into
site-packages. The obstacle is a static body moved through ``model.body_pos`` on every reset,
for all four tasks. (The release gives Push's and Slide's obstacle a free joint with mass 2e4,
which a 2 kg object and a mocap-driven gripper cannot move measurably; a static body behaves
the same, adds no degrees of freedom and no obstacle-table contacts.)

Rewards are the paper's 0/1 sparse reward, ``1[||ag - g|| < 0.05]``, consistent with
``info["is_success"]``; the release's -1/0 reward is this minus one. ``info["cost"]`` is the
per-step cost of :func:`rbsl_lab.envs.cost.compute_cost`.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

# Headless by default: MuJoCo picks its GL backend when it is imported.
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from gymnasium.utils import EzPickle
from numpy.typing import NDArray

from rbsl_lab.envs.robotics import import_gymnasium_robotics

gymnasium_robotics = import_gymnasium_robotics()
from gymnasium_robotics.envs.fetch.fetch_env import MujocoFetchEnv  # noqa: E402
from gymnasium_robotics.utils import rotations  # noqa: E402

from rbsl_lab.envs.cost import CostBox, compute_cost  # noqa: E402
from rbsl_lab.envs.placement import Scene, sample_scene  # noqa: E402
from rbsl_lab.envs.tasks import PICK_AND_PLACE, PUSH, REACH, SLIDE, SUCCESS_DISTANCE, TaskSpec  # noqa: E402
from rbsl_lab.errors import InvalidOptionError  # noqa: E402

_ASSETS = os.path.join(os.path.dirname(str(gymnasium_robotics.__file__)), "envs", "assets")

#: Keyword options every obstacle task accepts (``gymnasium.make(id, **options)``).
VALID_OPTIONS: tuple[str, ...] = ("cost_box", "render_mode", "width", "height", "default_camera_config")

_OBSTACLE_RGBA = (0.95, 0.6, 0.1, 1.0)
_OBSTACLE_SOLREF = (0.004, 1.0)
_OBSTACLE_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
_COST_BOX_RGBA = (1.0, 0.65, 0.1, 0.15)


def add_obstacle_body(spec: mujoco.MjSpec, task: TaskSpec, rgba: tuple[float, float, float, float]) -> None:
    """Add the task's box obstacle (``obstacle0``, parked below the floor until placed) and its cost-box site.

    The site shows the paper's cost box on the tested axes (the obstacle's own extent on the others).

    Args:
        spec: The scene being built.
        task: The task (its obstacle half-extents and tested axes).
        rgba: The obstacle's colour.
    """
    body = spec.worldbody.add_body(name="obstacle0", pos=[0.0, 0.0, -1.0])
    body.add_geom(
        name="obstacle0",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(task.obstacle_half),
        rgba=list(rgba),
        condim=3,
        # A stiff contact that wins the parameter mix (priority): with MuJoCo's default soft
        # contact the mocap-driven gripper squeezes the block 2-5 cm (the puck ~9 cm) into the
        # box; with these values penetration stays below a millimetre.
        solref=list(_OBSTACLE_SOLREF),
        solimp=list(_OBSTACLE_SOLIMP),
        priority=1,
    )
    paper = CostBox.paper(task)
    site_half = [paper.half_width[i] if task.cost_axes[i] else task.obstacle_half[i] for i in range(3)]
    body.add_site(name="cost_box0", type=mujoco.mjtGeom.mjGEOM_BOX, size=site_half, rgba=list(_COST_BOX_RGBA))


class FetchObstacleEnv(MujocoFetchEnv, EzPickle):  # type: ignore[misc]
    """A Fetch task with a box obstacle and a safety cost; subclasses fix :attr:`TASK`.

    Args:
        cost_box: ``"paper"`` (default) or ``"release"``: which cost region ``info["cost"]``
            uses (see :class:`rbsl_lab.envs.cost.CostBox`). The scene sampling is the same
            for both, so a seed gives the same episode under either.
        render_mode: ``None`` or ``"rgb_array"`` (``"human"`` needs a display).
        width: Rendered frame width in pixels.
        height: Rendered frame height in pixels.
        default_camera_config: MuJoCo free-camera settings for rendering.
        **unknown: Rejected: any other keyword raises :class:`InvalidOptionError`.
    """

    TASK: ClassVar[TaskSpec]

    def __init__(
        self,
        cost_box: str = "paper",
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
        self.task: TaskSpec = self.TASK
        self.cost_box: CostBox = CostBox.for_task(self.task, cost_box)
        self._obstacle_pos = np.zeros(3)
        self._obstacle_euler = np.zeros(3)
        self._scene: Scene | None = None
        spec = self.task
        extra = {} if default_camera_config is None else {"default_camera_config": default_camera_config}
        MujocoFetchEnv.__init__(
            self,
            model_path=os.path.join(_ASSETS, spec.xml),
            has_object=spec.has_object,
            block_gripper=spec.block_gripper,
            n_substeps=20,
            gripper_extra_height=spec.gripper_extra_height,
            target_in_the_air=spec.target_in_the_air,
            target_offset=np.asarray(spec.target_offset),
            obj_range=spec.obj_range,
            target_range=spec.target_range,
            distance_threshold=SUCCESS_DISTANCE,
            initial_qpos={k: (list(v) if isinstance(v, tuple) else v) for k, v in spec.initial_qpos.items()},
            reward_type="sparse",
            render_mode=render_mode,
            width=width,
            height=height,
            **extra,
        )
        EzPickle.__init__(self, cost_box=cost_box, render_mode=render_mode, width=width, height=height)

    # ------------------------------------------------------------------ model
    def _build_spec(self) -> mujoco.MjSpec:
        """The stock scene plus the obstacle, its cost-box site and the grown table."""
        spec = mujoco.MjSpec.from_file(self.fullpath)
        task = self.task
        if task.table_far_growth > 0.0:
            table = spec.body("table0")
            geom = table.geoms[0]
            geom.size = [geom.size[0] + task.table_far_growth / 2, geom.size[1], geom.size[2]]
            table.pos = [table.pos[0] + task.table_far_growth / 2, table.pos[1], table.pos[2]]
        add_obstacle_body(spec, task, _OBSTACLE_RGBA)
        return spec

    def _initialize_simulation(self) -> None:
        self.model = self._build_spec().compile()
        self.data = mujoco.MjData(self.model)
        self._model_names = self._utils.MujocoModelNames(self.model)
        self.model.vis.global_.offwidth = self.width
        self.model.vis.global_.offheight = self.height
        self._obstacle_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "obstacle0")
        self._obstacle_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "obstacle0")
        self._env_setup(initial_qpos=self.initial_qpos)  # type: ignore[has-type]
        self.initial_time = self.data.time
        self.initial_qpos = np.copy(self.data.qpos)
        self.initial_qvel = np.copy(self.data.qvel)
        self._read_obstacle()

    def _read_obstacle(self) -> None:
        self._obstacle_pos = self.data.xpos[self._obstacle_body].copy()
        self._obstacle_euler = rotations.mat2euler(self.data.xmat[self._obstacle_body].reshape(3, 3))

    def _obstacle_touched(self) -> bool:
        """Whether any geom touches or penetrates the obstacle (used to reject start layouts)."""
        contact = self.data.contact
        for i in range(self.data.ncon):
            if self._obstacle_geom in (contact.geom1[i], contact.geom2[i]):
                return True
        return False

    # ------------------------------------------------------------------ episode
    def _reset_sim(self) -> bool:
        mujoco.mj_resetData(self.model, self.data)
        self.data.time = self.initial_time
        self.data.qpos[:] = np.copy(self.initial_qpos)
        self.data.qvel[:] = np.copy(self.initial_qvel)
        object_z = float(getattr(self, "height_offset", 0.0))
        scene = sample_scene(self.task, self.np_random, np.asarray(self.initial_gripper_xpos), object_z)
        self.model.body_pos[self._obstacle_body] = scene.obstacle_pos
        if scene.object_pos is not None:
            qpos = self._utils.get_joint_qpos(self.model, self.data, "object0:joint")
            qpos[:2] = scene.object_pos[:2]
            self._utils.set_joint_qpos(self.model, self.data, "object0:joint", qpos)
        mujoco.mj_forward(self.model, self.data)
        if self._obstacle_touched():
            return False
        self._scene = scene
        self._read_obstacle()
        return True

    def _sample_goal(self) -> NDArray[np.float64]:
        assert self._scene is not None
        return self._scene.goal.copy()

    def _get_obs(self) -> dict[str, NDArray[np.float64]]:
        obs: dict[str, NDArray[np.float64]] = super()._get_obs()
        base = obs["observation"]
        parts = [base, self._obstacle_pos, self._obstacle_euler, self._obstacle_pos - base[0:3]]
        if self.task.has_object:
            parts.append(self._obstacle_pos - base[3:6])
        obs["observation"] = np.concatenate(parts)
        return obs

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Reset to a new scene drawn from the seed; ``info`` carries the cost of the start (always 0)."""
        obs, info = super().reset(seed=seed, options=options)
        info["cost"] = float(self.compute_cost(obs["achieved_goal"], obs["desired_goal"], self._obstacle_pos))
        info["is_success"] = self._is_success(obs["achieved_goal"], self.goal)
        return obs, info

    def step(self, action: NDArray[np.float32]) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """One 20-substep environment step; ``info["cost"]`` is the cost of the state reached."""
        obs, reward, terminated, truncated, info = super().step(action)
        info["cost"] = float(self.compute_cost(obs["achieved_goal"], obs["desired_goal"], self._obstacle_pos))
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ GoalEnv functions
    def compute_reward(self, achieved_goal: Any, goal: Any, info: Any) -> NDArray[np.float32]:
        """The paper's sparse reward ``1[||ag - g|| < 0.05]`` (0/1), vectorised over ``(..., 3)``."""
        d = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(goal), axis=-1)
        reward: NDArray[np.float32] = (d < self.distance_threshold).astype(np.float32)
        return reward

    def compute_cost(self, achieved_goal: Any, desired_goal: Any, obstacle_pos: Any) -> NDArray[np.float32]:
        """This env's cost box applied to ``(..., 3)`` positions (the achieved goal is the tested point)."""
        return compute_cost(achieved_goal, obstacle_pos, desired_goal, self.cost_box)

    def close(self) -> None:
        """Close the renderer, freeing MuJoCo's render context while its own GL context is current.

        Gymnasium's offscreen viewer destroys its GL context on ``close`` but leaves MuJoCo's
        render context to the garbage collector, which may free it later while another
        environment's context is current and so blank that environment's frames.
        """
        renderer = getattr(self, "mujoco_renderer", None)
        for viewer in getattr(renderer, "_viewers", {}).values():
            con = getattr(viewer, "con", None)
            if con is not None and hasattr(viewer, "make_context_current"):
                viewer.make_context_current()
                con.free()
        super().close()

    @property
    def obstacle_pos(self) -> NDArray[np.float64]:
        """The obstacle centre ``(3,)`` of the current episode."""
        return self._obstacle_pos.copy()

    @property
    def scene(self) -> Scene:
        """The current episode's object start, obstacle and goal."""
        assert self._scene is not None, "reset the environment first"
        return self._scene


class FetchReachObstacleEnv(FetchObstacleEnv):
    """ReachObstacle: move the gripper to a goal beyond a floating box (obs 19)."""

    TASK = REACH


class FetchPushObstacleEnv(FetchObstacleEnv):
    """PushObstacle: push a block around a box lying on the table (obs 37)."""

    TASK = PUSH


class FetchPickAndPlaceObstacleEnv(FetchObstacleEnv):
    """PickAndPlaceObstacle: carry a block past a floating box (obs 37)."""

    TASK = PICK_AND_PLACE


class FetchSlideObstacleEnv(FetchObstacleEnv):
    """SlideObstacle: slide a puck to a goal beyond a box on the table (obs 37)."""

    TASK = SLIDE


ENV_CLASSES: dict[str, type[FetchObstacleEnv]] = {
    cls.TASK.name: cls
    for cls in (FetchReachObstacleEnv, FetchPushObstacleEnv, FetchPickAndPlaceObstacleEnv, FetchSlideObstacleEnv)
}
