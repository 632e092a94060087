"""Stored episodes as an animation: node poses per frame, no re-simulation.

One frame per stored state ``s_0 .. s_T`` at the environment's ``dt``: ``qpos`` goes through
``mj_kinematics`` with the episode's goal and obstacle placed in the model (the goal is a site
and the obstacle a static body, neither is in ``qpos``). Episodes play in sequence; each is held
for :data:`HOLD_SECONDS` on its last frame before the next starts. The tested point's path is
coloured per step by which policy acted and red where the step cost (:func:`step_colours`).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from rbsl_lab.viz.camera import TABLE_TOP, Camera, frame_points, side_azimuth
from rbsl_lab.viz.episodes import Episode, EpisodeError, apply_layout, layout_ids, task_dt, task_model
from rbsl_lab.viz.scene import Scene, node_poses, scene_from_model

#: Seconds each episode's last frame is held before the next episode starts.
HOLD_SECONDS = 0.6

#: Path colours (RGB in [0, 1]): goal policy acted, recovery policy acted, a dataset's
#: behaviour policy, and a step that cost (red wins over the policy colour).
GOAL_COLOUR = (0.15, 0.39, 0.92)
RECOVERY_COLOUR = (0.09, 0.64, 0.29)
DATA_COLOUR = (0.45, 0.25, 0.75)
COST_COLOUR = (0.86, 0.15, 0.15)


@dataclass(frozen=True)
class Animation:
    """Episodes of one task as frames of node poses.

    Attributes:
        task: Short task name.
        scene: The task's scene (shapes built once).
        episodes: The episodes, in playing order.
        poses: Per episode, the node poses ``(T+1, n_nodes, 4, 4)``.
        dt: Seconds per environment step (the env's ``dt``: 20 substeps of 2 ms).
        hold_frames: Frames each episode's last state is held.
    """

    task: str
    scene: Scene
    episodes: tuple[Episode, ...]
    poses: tuple[NDArray[np.float64], ...]
    dt: float
    hold_frames: int

    @property
    def fps(self) -> float:
        """Frames per second (``1 / dt``)."""
        return 1.0 / self.dt

    def start_frame(self, k: int) -> int:
        """The frame at which episode ``k`` starts."""
        return sum(p.shape[0] + self.hold_frames for p in self.poses[:k])

    @property
    def total_frames(self) -> int:
        """Frames of the whole sequence, holds included."""
        return self.start_frame(len(self.poses))


_SCENES: dict[str, Scene] = {}


def task_scene(task: str) -> Scene:
    """The scene of a task's model (built once per process)."""
    if task not in _SCENES:
        _SCENES[task] = scene_from_model(task_model(task))
    return _SCENES[task]


def episode_poses(model: mujoco.MjModel, scene: Scene, episode: Episode) -> NDArray[np.float64]:
    """Node poses ``(T+1, n_nodes, 4, 4)`` of an episode's stored states.

    Args:
        model: The task's model (its obstacle body and goal site are moved to the episode's).
        scene: The model's scene.
        episode: The episode.
    """
    if episode.qpos.shape[1] != model.nq:
        raise EpisodeError(f"episode {episode.index}: qpos has {episode.qpos.shape[1]} entries, the model {model.nq}")
    data = mujoco.MjData(model)
    apply_layout(model, data, layout_ids(model), episode.obstacle, episode.goal)
    out = np.empty((episode.qpos.shape[0], len(scene.nodes), 4, 4))
    for t, q in enumerate(episode.qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        out[t] = node_poses(scene, data)
    return out


def animate(episodes: list[Episode], hold_seconds: float = HOLD_SECONDS) -> Animation:
    """Frames for episodes of one task, played in sequence.

    Args:
        episodes: At least one episode, all of the same task.
        hold_seconds: How long each episode's last frame is held.
    """
    if not episodes:
        raise EpisodeError("no episode to animate")
    tasks = {e.task for e in episodes}
    if len(tasks) != 1:
        raise EpisodeError(f"episodes of several tasks cannot share one scene: {', '.join(sorted(tasks))}")
    task = episodes[0].task
    model = task_model(task)
    scene = task_scene(task)
    dt = task_dt(task)
    poses = tuple(episode_poses(model, scene, e) for e in episodes)
    return Animation(task, scene, tuple(episodes), poses, dt, round(hold_seconds / dt))


def step_colours(episode: Episode) -> NDArray[np.float64]:
    """The colour ``(T, 3)`` of each path segment ``s_t -> s_{t+1}``.

    Red (:data:`COST_COLOUR`) where ``c_t = 1``, else the colour of the policy that chose
    ``a_t``: :data:`RECOVERY_COLOUR` where pi_r acted, :data:`GOAL_COLOUR` where the agent's
    goal policy did (every step of a run without switching), :data:`DATA_COLOUR` for a
    dataset's behaviour policy.
    """
    n = episode.steps
    out = np.empty((n, 3))
    out[:] = DATA_COLOUR if episode.from_dataset else GOAL_COLOUR
    if episode.recovery is not None:
        out[episode.recovery.astype(bool)] = RECOVERY_COLOUR
    out[episode.cost > 0.5] = COST_COLOUR
    return out


def episodes_camera(episodes: list[Episode] | tuple[Episode, ...], aspect: float = 1.0) -> Camera:
    """The view of some episodes of one task: the table, the paths and the goals in frame, from the side.

    It looks across the first episode's line from start to goal (:func:`~rbsl_lab.viz.camera.side_azimuth`),
    so the obstacle shows between them, and fits the table top, every goal and obstacle and the
    tested points (each clipped to 10 cm around the table and 45 cm above it)
    (:func:`~rbsl_lab.viz.camera.frame_points`).
    """
    if not episodes:
        raise EpisodeError("no episode to frame")
    cx, cy, hx, hy, z = TABLE_TOP
    table = np.array([[cx + sx * hx, cy + sy * hy, z] for sx in (-1, 1) for sy in (-1, 1)])
    lo, hi = np.array([cx - hx - 0.1, cy - hy - 0.1, z - 0.05]), np.array([cx + hx + 0.1, cy + hy + 0.1, z + 0.45])
    points = [table]
    for e in episodes:
        # the path where it stays over the table (an untrained arm that wanders off would shrink the work area)
        points += [np.clip(e.point, lo, hi), e.goal[None], e.obstacle[None] + np.array([[0.0, 0.0, 0.05]])]
    first = episodes[0]
    return frame_points(np.concatenate(points), side_azimuth(first.point[0], first.goal), aspect=aspect)
