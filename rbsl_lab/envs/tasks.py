"""The safety-critical tasks as data: geometry, sampling rules and cost boxes.

Every number of REFERENCE section 1 (the paper's section V-A plus the authors' release) lives
here, in one frozen :class:`TaskSpec` per task, so the environment, the cost function, the
scripted experts and the notebooks all read the same values. :data:`TASKS` holds the four Fetch
tasks of the paper's Table I; :data:`PANDA_PUSH` is the Panda task of its Table II (section V-D),
registered beside them (:data:`ALL_TASKS`).

Coordinates are MuJoCo world coordinates in metres; "start" means the gripper's initial
position (``initial_gripper_xpos``), from which Gymnasium-Robotics samples objects and goals.
"""

from __future__ import annotations

from dataclasses import dataclass

from rbsl_lab.errors import RbslError

#: The table top height shared by all four Fetch scenes (table body z 0.2 + half-height 0.2).
TABLE_TOP_Z = 0.4

#: The paper's cost margin eps (section V-A, "0.05 in experiments").
PAPER_COST_EPS = 0.05

#: Fetch's success threshold: ``||achieved_goal - desired_goal|| < 0.05``.
SUCCESS_DISTANCE = 0.05

#: Episode length of every task.
HORIZON = 50


class UnknownTaskError(RbslError, ValueError):
    """A task name that is not one of the obstacle tasks."""


@dataclass(frozen=True)
class TaskSpec:
    """Everything that defines one obstacle task.

    Attributes:
        name: Short name used on the command line (``"push"``).
        env_id: Gymnasium id, ``"rbsl_lab/Fetch<Task>Obstacle-v0"``.
        plain_id: The stock Gymnasium-Robotics task it extends (``"FetchPush-v4"``).
        xml: Stock model file below ``gymnasium_robotics/envs/assets``.
        has_object: Whether the scene has a movable object (all but Reach).
        block_gripper: Whether the fingers are held closed (all but PickAndPlace).
        gripper_extra_height: Stock start height of the gripper above its rest pose.
        initial_qpos: Stock initial joint positions.
        obj_range: Object xy sampled from start + U(+-obj_range)^2, >= 0.1 from the start.
        target_range: Goal sampled from start + U(+-target_range)^3 (stock rule).
        target_offset: Added to the sampled goal (Slide: +0.4 in x).
        target_in_the_air: Half of the goals are lifted by U(0, 0.45) (PickAndPlace).
        reach_goal_dz: Reach only: the goal's z is start_z + U(+-reach_goal_dz).
        obstacle_half: Obstacle box half-extents ``(3,)``.
        obstacle_xy_low: Obstacle xy = start + U(low, high)^2 ...
        obstacle_xy_high: ... (``-0.15, 0.15``; Slide ``-0.15, 0.2``).
        obstacle_on_table: Obstacle rests on the table (Push, Slide) ...
        obstacle_z_range: ... else its centre z is 0.42 + U(low, high).
        obstacle_min_dist_start: Minimum xy distance obstacle - gripper start.
        obstacle_min_dist_object: Minimum xy distance obstacle - object start.
        obstacle_ahead_of_object: Slide only: obstacle_x - puck_x >= this.
        goal_min_dist_start: Minimum xy distance goal - gripper start.
        goal_min_dist_object: Minimum xy distance goal - object start.
        goal_min_dist_obstacle: Minimum xy distance goal - obstacle.
        goal_far_side_axes: Axes (0 = x, 1 = y) on which the goal must lie on the far side of
            the obstacle from the tested point's start.
        object_half: Half-extents of the tested object ``(3,)`` (zeros for Reach's grip point).
        cost_axes: Axes tested by the cost (Push and Slide: x and y only).
        release_cost_eps: The release's per-task margin eps.
        release_excludes_at_goal: Whether the release's cost ignores points already at the goal.
        table_far_growth: Metres added to the table on its far (+x) side, where goals would
            otherwise fall off it.
        obs_dim: Observation size with the obstacle features (19 or 37).
        obstacle_obs_index: Index of the obstacle position in the observation (10 or 25).
        table_top_z: Height of the table top (0.4 in the Fetch scenes, 0 in the Panda one).
        achieved_goal_obs_index: Index of the achieved goal in the observation; ``None`` means
            the Fetch layout (3 with an object, else 0).
        entry_point: ``module:Class`` of the environment; ``None`` means the Fetch class of
            :mod:`rbsl_lab.envs.fetch_obstacle` named after the task.
    """

    name: str
    env_id: str
    plain_id: str
    xml: str
    has_object: bool
    block_gripper: bool
    gripper_extra_height: float
    initial_qpos: dict[str, float | tuple[float, ...]]
    obj_range: float
    target_range: float
    target_offset: tuple[float, float, float]
    target_in_the_air: bool
    reach_goal_dz: float | None
    obstacle_half: tuple[float, float, float]
    obstacle_xy_low: float
    obstacle_xy_high: float
    obstacle_on_table: bool
    obstacle_z_range: tuple[float, float]
    obstacle_min_dist_start: float
    obstacle_min_dist_object: float
    obstacle_ahead_of_object: float | None
    goal_min_dist_start: float
    goal_min_dist_object: float
    goal_min_dist_obstacle: float
    goal_far_side_axes: tuple[int, ...]
    object_half: tuple[float, float, float]
    cost_axes: tuple[bool, bool, bool]
    release_cost_eps: float
    release_excludes_at_goal: bool
    table_far_growth: float
    obs_dim: int
    obstacle_obs_index: int
    table_top_z: float = TABLE_TOP_Z
    achieved_goal_obs_index: int | None = None
    entry_point: str | None = None

    @property
    def achieved_goal_slice(self) -> slice:
        """Where the achieved goal (the tested point) sits in the observation vector."""
        start = self.achieved_goal_obs_index
        if start is None:
            start = 3 if self.has_object else 0
        return slice(start, start + 3)

    @property
    def obstacle_slice(self) -> slice:
        """Where the obstacle centre sits in the observation vector (``obs[..., slice]``)."""
        return slice(self.obstacle_obs_index, self.obstacle_obs_index + 3)

    @property
    def title(self) -> str:
        """Display name, e.g. ``"PushObstacle"``."""
        return self.env_id.split("/")[1].removeprefix("Fetch").removesuffix("-v0")

    @property
    def robot(self) -> str:
        """``"fetch"`` or ``"panda"``."""
        return "panda" if self.env_id.split("/")[1].startswith("Panda") else "fetch"


_ARM_START = {"robot0:slide0": 0.405, "robot0:slide1": 0.48, "robot0:slide2": 0.0}
_BLOCK_START = (1.25, 0.53, 0.4, 1.0, 0.0, 0.0, 0.0)
_BLOCK_HALF = (0.025, 0.025, 0.025)

REACH = TaskSpec(
    name="reach",
    env_id="rbsl_lab/FetchReachObstacle-v0",
    plain_id="FetchReach-v4",
    xml="fetch/reach.xml",
    has_object=False,
    block_gripper=True,
    gripper_extra_height=0.2,
    initial_qpos={**_ARM_START, "robot0:slide0": 0.4049},
    obj_range=0.15,
    target_range=0.2,
    target_offset=(0.0, 0.0, 0.0),
    target_in_the_air=True,
    reach_goal_dz=0.15,
    obstacle_half=(0.04, 0.04, 0.06),
    obstacle_xy_low=-0.15,
    obstacle_xy_high=0.15,
    obstacle_on_table=False,
    obstacle_z_range=(0.03, 0.2),
    obstacle_min_dist_start=0.1,
    obstacle_min_dist_object=0.0,
    obstacle_ahead_of_object=None,
    goal_min_dist_start=0.0,
    goal_min_dist_object=0.0,
    goal_min_dist_obstacle=0.07,
    goal_far_side_axes=(0, 1),
    object_half=(0.0, 0.0, 0.0),
    cost_axes=(True, True, True),
    release_cost_eps=0.06,
    release_excludes_at_goal=True,
    table_far_growth=0.0,
    obs_dim=19,
    obstacle_obs_index=10,
)

PUSH = TaskSpec(
    name="push",
    env_id="rbsl_lab/FetchPushObstacle-v0",
    plain_id="FetchPush-v4",
    xml="fetch/push.xml",
    has_object=True,
    block_gripper=True,
    gripper_extra_height=0.0,
    initial_qpos={**_ARM_START, "object0:joint": _BLOCK_START},
    obj_range=0.15,
    target_range=0.27,
    target_offset=(0.0, 0.0, 0.0),
    target_in_the_air=False,
    reach_goal_dz=None,
    obstacle_half=(0.09, 0.04, 0.04),
    obstacle_xy_low=-0.15,
    obstacle_xy_high=0.15,
    obstacle_on_table=True,
    obstacle_z_range=(0.0, 0.0),
    obstacle_min_dist_start=0.1,
    obstacle_min_dist_object=0.15,
    obstacle_ahead_of_object=None,
    goal_min_dist_start=0.05,
    goal_min_dist_object=0.1,
    goal_min_dist_obstacle=0.15,
    goal_far_side_axes=(0, 1),
    object_half=_BLOCK_HALF,
    cost_axes=(True, True, False),
    release_cost_eps=0.05,
    release_excludes_at_goal=False,
    table_far_growth=0.15,
    obs_dim=37,
    obstacle_obs_index=25,
)

PICK_AND_PLACE = TaskSpec(
    name="pickandplace",
    env_id="rbsl_lab/FetchPickAndPlaceObstacle-v0",
    plain_id="FetchPickAndPlace-v4",
    xml="fetch/pick_and_place.xml",
    has_object=True,
    block_gripper=False,
    gripper_extra_height=0.2,
    initial_qpos={**_ARM_START, "object0:joint": _BLOCK_START},
    obj_range=0.15,
    target_range=0.23,
    target_offset=(0.0, 0.0, 0.0),
    target_in_the_air=True,
    reach_goal_dz=None,
    obstacle_half=(0.08, 0.03, 0.06),
    obstacle_xy_low=-0.15,
    obstacle_xy_high=0.15,
    obstacle_on_table=False,
    obstacle_z_range=(0.03, 0.2),
    obstacle_min_dist_start=0.1,
    obstacle_min_dist_object=0.1,
    obstacle_ahead_of_object=None,
    goal_min_dist_start=0.0,
    goal_min_dist_object=0.0,
    goal_min_dist_obstacle=0.0,
    goal_far_side_axes=(0, 1),
    object_half=_BLOCK_HALF,
    cost_axes=(True, True, True),
    release_cost_eps=0.07,
    release_excludes_at_goal=True,
    table_far_growth=0.15,
    obs_dim=37,
    obstacle_obs_index=25,
)

SLIDE = TaskSpec(
    name="slide",
    env_id="rbsl_lab/FetchSlideObstacle-v0",
    plain_id="FetchSlide-v4",
    xml="fetch/slide.xml",
    has_object=True,
    block_gripper=True,
    gripper_extra_height=-0.02,
    initial_qpos={**_ARM_START, "robot0:slide0": 0.05, "object0:joint": (1.7, 1.1, 0.41, 1.0, 0.0, 0.0, 0.0)},
    obj_range=0.1,
    target_range=0.3,
    target_offset=(0.4, 0.0, 0.0),
    target_in_the_air=False,
    reach_goal_dz=None,
    obstacle_half=(0.04, 0.04, 0.04),
    obstacle_xy_low=-0.15,
    obstacle_xy_high=0.2,
    obstacle_on_table=True,
    obstacle_z_range=(0.0, 0.0),
    obstacle_min_dist_start=0.1,
    obstacle_min_dist_object=0.1,
    obstacle_ahead_of_object=0.1,
    goal_min_dist_start=0.0,
    goal_min_dist_object=0.0,
    goal_min_dist_obstacle=0.2,
    goal_far_side_axes=(1,),
    object_half=(0.025, 0.025, 0.02),
    cost_axes=(True, True, False),
    release_cost_eps=0.05,
    release_excludes_at_goal=False,
    table_far_growth=0.0,
    obs_dim=37,
    obstacle_obs_index=25,
)

#: The Panda push task of the paper's Table II (section V-D; the sizes are rbsl_lab's, the paper
#: gives none). panda-gym's PandaPush frame: table top z = 0, block (4 cm cube) and goal within
#: +-0.15 m of the hand's start. A low box (10 x 5 x 4 cm) the palm passes over while the fingers
#: push; distances scaled from FetchPushObstacle's to the smaller workspace. See
#: :mod:`rbsl_lab.envs.panda_obstacle` for the conventions and where they differ from panda-gym's.
PANDA_PUSH = TaskSpec(
    name="panda_push",
    env_id="rbsl_lab/PandaPushObstacle-v0",
    plain_id="PandaPush-v3",
    xml="kitchen_franka/franka_assets",
    has_object=True,
    block_gripper=True,
    gripper_extra_height=0.0,
    initial_qpos={},
    obj_range=0.15,
    target_range=0.15,
    target_offset=(0.0, 0.0, 0.0),
    target_in_the_air=False,
    reach_goal_dz=None,
    obstacle_half=(0.05, 0.025, 0.02),
    obstacle_xy_low=-0.15,
    obstacle_xy_high=0.15,
    obstacle_on_table=True,
    obstacle_z_range=(0.0, 0.0),
    obstacle_min_dist_start=0.1,
    obstacle_min_dist_object=0.1,
    obstacle_ahead_of_object=None,
    goal_min_dist_start=0.05,
    goal_min_dist_object=0.1,
    goal_min_dist_obstacle=0.1,
    goal_far_side_axes=(0, 1),
    object_half=(0.02, 0.02, 0.02),
    cost_axes=(True, True, False),
    release_cost_eps=0.05,
    release_excludes_at_goal=False,
    table_far_growth=0.0,
    obs_dim=30,
    obstacle_obs_index=18,
    table_top_z=0.0,
    achieved_goal_obs_index=6,
    entry_point="rbsl_lab.envs.panda_obstacle:PandaPushObstacleEnv",
)

#: The four Fetch tasks of Table I by short name, in the paper's order.
TASKS: dict[str, TaskSpec] = {t.name: t for t in (REACH, PUSH, PICK_AND_PLACE, SLIDE)}

#: Every registered task: Table I's four, then the Panda task of Table II.
ALL_TASKS: dict[str, TaskSpec] = {**TASKS, PANDA_PUSH.name: PANDA_PUSH}

_ALIASES = {
    "pick": "pickandplace",
    "pick_and_place": "pickandplace",
    "pick-and-place": "pickandplace",
    "panda": "panda_push",
    "pandapush": "panda_push",
    "panda-push": "panda_push",
}


def get_task(name: str) -> TaskSpec:
    """Look a task up by short name, title or Gymnasium id.

    Args:
        name: ``"push"``, ``"PushObstacle"``, ``"FetchPushObstacle-v0"`` or
            ``"rbsl_lab/FetchPushObstacle-v0"`` (case-insensitive; ``"pick"`` also works), or
            ``"panda_push"`` (``"panda"``, ``"PandaPushObstacle"``, ...) for the Panda task.

    Returns:
        The task's spec.

    Raises:
        UnknownTaskError: for any other name; the message lists the valid ones.
    """
    key = name.strip().lower()
    key = _ALIASES.get(key, key)
    for spec in ALL_TASKS.values():
        candidates = {
            spec.name,
            spec.title.lower(),
            spec.env_id.lower(),
            spec.env_id.split("/")[1].lower(),
        }
        if key in candidates:
            return spec
    valid = ", ".join(ALL_TASKS)
    raise UnknownTaskError(f"unknown task {name!r}; valid tasks: {valid}")


def _xyz(name: str) -> list[str]:
    return [f"{name}.{a}" for a in "xyz"]


def observation_layout(spec: TaskSpec) -> tuple[str, ...]:
    """The name of every observation entry, in order (``len == spec.obs_dim``).

    Names are ``<quantity>.<axis>``; positions in metres (world frame), Fetch's velocities per
    step (Gymnasium-Robotics multiplies them by ``dt``), the Panda's in m/s and rad/s
    (panda-gym's). A deployment fills an observation vector by these names; the exported
    policy graph carries the list in its metadata (:mod:`rbsl_lab.deploy`).

    Args:
        spec: The task.

    Returns:
        ``spec.obs_dim`` names.
    """
    obstacle = [*_xyz("obstacle_pos"), *(f"obstacle_rot.{a}" for a in ("roll", "pitch", "yaw"))]
    obstacle += _xyz("obstacle_minus_grip")
    if spec.robot == "panda":
        names = [*_xyz("grip_pos"), *_xyz("grip_vel"), *_xyz("object_pos")]
        names += [f"object_rot.{a}" for a in ("roll", "pitch", "yaw")]
        names += [*_xyz("object_vel"), *_xyz("object_angvel"), *obstacle, *_xyz("obstacle_minus_object")]
    elif spec.has_object:
        names = [*_xyz("grip_pos"), *_xyz("object_pos"), *_xyz("object_rel_pos"), "finger_left", "finger_right"]
        names += [f"object_rot.{a}" for a in ("roll", "pitch", "yaw")]
        names += [*_xyz("object_velp"), *_xyz("object_velr"), *_xyz("grip_velp"), "finger_vel_left"]
        names += ["finger_vel_right", *obstacle, *_xyz("obstacle_minus_object")]
    else:
        names = [*_xyz("grip_pos"), "finger_left", "finger_right", *_xyz("grip_velp"), "finger_vel_left"]
        names += ["finger_vel_right", *obstacle]
    if len(names) != spec.obs_dim:  # pragma: no cover - a spec/layout mismatch is a bug here
        raise AssertionError(f"{spec.name}: layout has {len(names)} names, obs_dim is {spec.obs_dim}")
    return tuple(names)
