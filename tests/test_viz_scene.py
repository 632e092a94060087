"""The MuJoCo -> meshcat conversion: every drawn object sits where MuJoCo puts its geom or site.

The checks decode the msgpack commands the viewer receives (no server): a node's pose from its
``set_transform`` or from the animation's keyframes, composed with its visual's fixed pose,
must equal MuJoCo's ``geom_xpos``/``geom_xmat`` (``site_xpos``/``site_xmat``) to 1e-6.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import pytest
import umsgpack

from rbsl_lab.envs import TASKS
from rbsl_lab.viz.animation import animate
from rbsl_lab.viz.commands import animation_command, node_path, pack, pose_commands, scene_commands, visual_path
from rbsl_lab.viz.episodes import Episode, apply_layout, layout_ids, task_model
from rbsl_lab.viz.scene import HIDDEN_GROUP, scene_from_model


def from_column_major(values: list[float]) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).reshape(4, 4).T


def decoded(commands: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """What the viewer gets: the commands through msgpack and back."""
    return [umsgpack.unpackb(b) for b in pack(commands)]


def transforms(commands: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    return {c["path"]: from_column_major(c["matrix"]) for c in decoded(commands) if c["type"] == "set_transform"}


def mujoco_pose(model: mujoco.MjModel, data: mujoco.MjData, source: str, index: int) -> np.ndarray:
    out = np.eye(4)
    if source == "geom":
        out[:3, :3], out[:3, 3] = data.geom_xmat[index].reshape(3, 3), data.geom_xpos[index]
    else:
        out[:3, :3], out[:3, 3] = data.site_xmat[index].reshape(3, 3), data.site_xpos[index]
    return out


def some_states(task: str, n: int = 4) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(qpos, obstacle, goal): the start of a real episode, then joints bent at random."""
    from rbsl_lab.envs import make

    env = make(task)
    obs, _ = env.reset(seed=11)
    u: Any = env.unwrapped
    base = u.data.qpos.copy()
    obstacle, goal = u.obstacle_pos, obs["desired_goal"].copy()
    env.close()
    rng = np.random.default_rng(0)
    states = [(base, obstacle, goal)]
    for _ in range(n - 1):
        q = base + rng.normal(0.0, 0.3, size=base.shape)
        states.append((q, obstacle + rng.normal(0, 0.05, 3), goal + rng.normal(0, 0.05, 3)))
    return states


@pytest.mark.parametrize("task", list(TASKS))
def test_every_object_sits_on_its_mujoco_pose(task: str) -> None:
    model = task_model(task)
    scene = scene_from_model(model)
    fixed = transforms(scene_commands(scene))
    data = mujoco.MjData(model)
    ids = layout_ids(model)
    names = {v.name for v in scene.visuals}
    # the whole scene is there: robot links, table, object, obstacle, translucent cost box, goal
    assert {"obstacle0", "cost_box0", "target0", "robot0:gripper_link", "robot0:shoulder_lift_link"} <= names
    assert (task == "reach") == ("object0" not in {v.name for v in scene.visuals if v.source == "geom"})
    assert scene.visual("cost_box0").rgba[3] < 1.0
    assert len([v for v in scene.visuals if v.shape.kind == "mesh"]) == 15
    for qpos, obstacle, goal in some_states(task):
        apply_layout(model, data, ids, obstacle, goal)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        nodes = transforms(pose_commands(scene, _poses(scene, data)))
        for v in scene.visuals:
            world = nodes[node_path(scene, v.node)]
            if v.source == "geom":
                world = world @ fixed[visual_path(scene, v)]
            np.testing.assert_allclose(world, mujoco_pose(model, data, v.source, v.index), atol=1e-6, err_msg=v.name)
        np.testing.assert_allclose(data.site_xpos[ids.goal_site], goal, atol=1e-9)
        np.testing.assert_allclose(data.xpos[ids.obstacle_body], obstacle, atol=1e-9)


def _poses(scene: Any, data: mujoco.MjData) -> np.ndarray:
    from rbsl_lab.viz.scene import node_poses

    return node_poses(scene, data)


def quat_to_matrix_xyzw(q: list[float]) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.array([q[3], q[0], q[1], q[2]]))
    return m.reshape(3, 3)


@pytest.mark.parametrize("task", ["reach", "slide"])
def test_animation_keyframes_are_the_stored_states(task: str) -> None:
    """Each keyframe of the decoded animation equals MuJoCo's pose of that stored qpos."""
    model = task_model(task)
    states = some_states(task, 3)
    n = 3
    steps = np.stack([s[0] for s in states])  # three "steps" of one episode
    ep = Episode(
        task=task,
        qpos=steps,
        point=np.zeros((n, 3)),
        goal=states[0][2],
        obstacle=states[0][1],
        cost=np.zeros(n - 1),
        recovery=None,
        q_c=None,
        success=False,
        label="test",
        index=0,
    )
    anim = animate([ep])
    (cmd,) = decoded([animation_command(anim)])
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    assert clips, "nothing is animated"
    fixed = transforms(scene_commands(anim.scene))
    data = mujoco.MjData(model)
    apply_layout(model, data, layout_ids(model), ep.obstacle, ep.goal)
    for t in range(n):
        data.qpos[:] = steps[t]
        mujoco.mj_kinematics(model, data)
        for v in anim.scene.visuals:
            path = node_path(anim.scene, v.node)
            if path not in clips:  # a node that never moves keeps its set_transform
                continue
            tracks = {tr["name"]: tr for tr in clips[path]["tracks"]}
            assert tracks[".position"]["times"][t] == t
            node = np.eye(4)
            node[:3, 3] = tracks[".position"]["values"][3 * t : 3 * t + 3]
            node[:3, :3] = quat_to_matrix_xyzw(tracks[".quaternion"]["values"][4 * t : 4 * t + 4])
            world = node @ fixed[visual_path(anim.scene, v)] if v.source == "geom" else node
            np.testing.assert_allclose(world, mujoco_pose(model, data, v.source, v.index), atol=1e-6, err_msg=v.name)


ALL_SHAPES = """
<mujoco>
  <asset>
    <material name="blue" rgba="0 0 1 1"/>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="2 3 0.1" material="blue"/>
    <body name="arm" pos="0.1 0.2 0.3">
      <joint name="hinge" type="hinge" axis="0 1 0"/>
      <geom name="box" type="box" size="0.1 0.2 0.3" pos="0.1 0 0" euler="10 20 30" rgba="1 0 0 1"/>
      <geom name="ball" type="sphere" size="0.05" pos="0 0.3 0"/>
      <geom name="pill" type="capsule" size="0.02 0.1" pos="0 0 0.4" euler="0 90 0"/>
      <geom name="can" type="cylinder" size="0.03 0.06" pos="0.2 0.1 0" euler="45 0 0"/>
      <geom name="egg" type="ellipsoid" size="0.1 0.05 0.02" pos="-0.2 0 0"/>
      <geom name="tet" type="mesh" mesh="tet" pos="0 -0.2 0"/>
      <geom name="hidden" type="box" size="0.1 0.1 0.1" group="3"/>
      <geom name="clear" type="box" size="0.1 0.1 0.1" rgba="1 1 1 0"/>
      <site name="marker" type="sphere" size="0.01" pos="0 0 0.1" rgba="0 1 0 0.5"/>
    </body>
    <body name="free" pos="0.5 0 0">
      <freejoint/>
      <geom name="puck" type="cylinder" size="0.04 0.01"/>
    </body>
    <body name="handle" mocap="true"><geom name="mocap_geom" type="box" size="0.01 0.01 0.01"/></body>
  </worldbody>
</mujoco>
"""


def test_every_geom_type_converts_with_its_size_colour_and_pose() -> None:
    model = mujoco.MjModel.from_xml_string(ALL_SHAPES)
    scene = scene_from_model(model)
    kinds = {v.name: v.shape.kind for v in scene.visuals}
    assert kinds == {
        "floor": "plane",
        "box": "box",
        "ball": "sphere",
        "pill": "capsule",
        "can": "cylinder",
        "egg": "ellipsoid",
        "tet": "mesh",
        "puck": "cylinder",
        "marker": "sphere",
    }, "hidden group, transparent and mocap geoms must be left out"
    assert HIDDEN_GROUP == 3
    assert scene.visual("floor").rgba == (0.0, 0.0, 1.0, 1.0)  # default rgba: the material's colour
    assert scene.visual("box").rgba == (1.0, 0.0, 0.0, 1.0)
    # the canonical three.js shapes map onto MuJoCo's: cylinders and capsules turn y onto z
    for name in ("pill", "can"):
        np.testing.assert_allclose(scene.visual(name).shape.intrinsic @ [0, 1, 0, 0], [0, 0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(np.diag(scene.visual("egg").shape.intrinsic)[:3], [0.1, 0.05, 0.02])
    objects = [c for c in decoded(scene_commands(scene)) if c["type"] == "set_object"]
    geoms = {c["path"]: c["object"]["geometries"][0] for c in objects}
    box = geoms[visual_path(scene, scene.visual("box"))]
    assert (box["width"], box["height"], box["depth"]) == pytest.approx((0.2, 0.4, 0.6))
    can = geoms[visual_path(scene, scene.visual("can"))]
    assert (can["radiusTop"], can["height"]) == pytest.approx((0.03, 0.12))
    tet = geoms[visual_path(scene, scene.visual("tet"))]
    verts = np.frombuffer(tet["data"]["attributes"]["position"]["array"].data, dtype=np.float32).reshape(-1, 3)
    np.testing.assert_array_equal(verts, model.mesh_vert[: model.mesh_vertnum[0]])
    # poses for a few states of the hinge and the free joint
    data = mujoco.MjData(model)
    fixed = transforms(scene_commands(scene))
    rng = np.random.default_rng(1)
    for _ in range(4):
        data.qpos[:] = rng.normal(size=model.nq)
        data.qpos[4:8] /= np.linalg.norm(data.qpos[4:8])
        mujoco.mj_kinematics(model, data)
        nodes = transforms(pose_commands(scene, _poses(scene, data)))
        for v in scene.visuals:
            world = nodes[node_path(scene, v.node)]
            if v.source == "geom":
                world = world @ fixed[visual_path(scene, v)]
            np.testing.assert_allclose(world, mujoco_pose(model, data, v.source, v.index), atol=1e-6, err_msg=v.name)
