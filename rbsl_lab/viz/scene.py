"""A MuJoCo model as a viewer-independent scene: shapes, colours and the poses that move them.

:func:`scene_from_model` reads everything from the compiled ``MjModel`` (never from mesh files):
every visible geom and site becomes a :class:`Visual` (its :class:`Shape`, RGBA colour and a
fixed pose in its parent's frame). Geoms hang under their body; sites are nodes of their own,
placed from ``site_xpos``/``site_xmat``, because an environment may move a site between
episodes by editing ``model.site_pos`` (Fetch's goal marker ``target0``). :func:`node_poses`
turns one MuJoCo state into the world pose of every node, so a frame of an animation is one
``(n_nodes, 4, 4)`` array and the shapes are built once.

Visibility follows MuJoCo's defaults: geom and site groups 0-2 are drawn, >= 3 hidden; a fully
transparent element (alpha 0) is skipped; so are the geoms of mocap bodies (a control handle
whose pose lives in ``data.mocap_pos``, not in ``qpos``, so stored episodes cannot place it).
A geom's colour is its ``rgba`` unless that is MuJoCo's default and a material is set, then the
material's (MuJoCo's rule); textures are not carried over.

The world pose of a geom is ``node_pose @ visual.local``; for MuJoCo's own geoms this equals
``T(geom_xpos, geom_xmat)``. ``Shape.intrinsic`` maps the viewer's canonical primitive (three.js
conventions: cylinders and lathes along y, unit spheres) onto MuJoCo's (along z, radii).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray

ShapeKind = Literal["box", "sphere", "ellipsoid", "capsule", "cylinder", "plane", "mesh"]

#: MuJoCo's default geom/site rgba: a material's colour wins only when the rgba was left at it.
DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)

#: The first geom/site group MuJoCo hides by default.
HIDDEN_GROUP = 3

#: Size of an "infinite" MuJoCo plane (size 0) when drawn, metres.
INFINITE_PLANE = 10.0

_GEOM_KINDS: dict[int, ShapeKind] = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
    int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}


def pose_matrix(pos: NDArray[Any], mat: NDArray[Any]) -> NDArray[np.float64]:
    """A 4x4 homogeneous transform from a position ``(3,)`` and a rotation ``(3, 3)`` or ``(9,)``."""
    out = np.eye(4)
    out[:3, :3] = np.asarray(mat, dtype=np.float64).reshape(3, 3)
    out[:3, 3] = np.asarray(pos, dtype=np.float64)
    return out


def quat_matrix(quat: NDArray[Any]) -> NDArray[np.float64]:
    """The rotation ``(3, 3)`` of a MuJoCo quaternion ``(w, x, y, z)``."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64))
    return mat.reshape(3, 3)


def _rot_x_90() -> NDArray[np.float64]:
    """Rotation taking the y axis to z (three.js cylinders and lathes run along y, MuJoCo's along z)."""
    out = np.eye(4)
    out[1:3, 1:3] = [[0.0, -1.0], [1.0, 0.0]]
    return out


@dataclass(frozen=True)
class Mesh:
    """Triangle mesh data in the geom frame (MuJoCo's compiled, scaled and re-centred vertices).

    Attributes:
        vertices: ``(V, 3)`` float32 positions.
        normals: ``(V, 3)`` float32 vertex normals.
        faces: ``(F, 3)`` uint32 vertex indices, or ``None`` for a non-indexed triangle list
            (used where MuJoCo's faces index normals differently from positions).
    """

    vertices: NDArray[np.float32]
    normals: NDArray[np.float32]
    faces: NDArray[np.uint32] | None


@dataclass(frozen=True)
class Shape:
    """One primitive or mesh, in MuJoCo's parameters.

    Attributes:
        kind: ``box``, ``sphere``, ``ellipsoid``, ``capsule``, ``cylinder``, ``plane`` or ``mesh``.
        size: MuJoCo's size vector ``(3,)``: half-extents (box, plane x/y), radius (sphere),
            radii (ellipsoid), radius and half-length (capsule, cylinder); unused for meshes.
        mesh_id: The model's mesh index (meshes only; geoms sharing a mesh share its data).
        intrinsic: ``(4, 4)`` transform from the viewer's canonical primitive to MuJoCo's
            (identity, the y-to-z turn of cylinders and capsules, or an ellipsoid's radii).
    """

    kind: ShapeKind
    size: tuple[float, float, float]
    mesh_id: int = -1
    intrinsic: NDArray[np.float64] = field(default_factory=lambda: np.eye(4), compare=False)


@dataclass(frozen=True)
class Visual:
    """A drawn geom or site.

    Attributes:
        name: Unique name (the MuJoCo name, or ``geom<i>`` / ``site<i>`` when unnamed).
        source: ``"geom"`` or ``"site"``.
        index: The geom or site index in the model.
        node: Index into :attr:`Scene.nodes` of the node it hangs under.
        local: ``(4, 4)`` pose in the node's frame (``T(geom_pos, geom_quat)``; identity for sites).
        shape: The shape.
        rgba: Colour and opacity.
    """

    name: str
    source: Literal["geom", "site"]
    index: int
    node: int
    local: NDArray[np.float64]
    shape: Shape
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Node:
    """A frame that moves: a body (pose ``xpos``/``xmat``) or a site (``site_xpos``/``site_xmat``).

    Attributes:
        name: The body's or site's name (unique among nodes of its kind).
        kind: ``"body"`` or ``"site"``.
        index: The body or site index.
    """

    name: str
    kind: Literal["body", "site"]
    index: int


@dataclass(frozen=True)
class Scene:
    """Everything a viewer needs to draw a model; built once, animated by node poses.

    Attributes:
        nodes: The moving frames (bodies with visible geoms, then visible sites).
        visuals: The drawn geoms and sites.
        meshes: Mesh data by model mesh index (each read once).
        skipped: ``(name, reason)`` of geoms that could not be drawn (height fields, SDFs).
    """

    nodes: tuple[Node, ...]
    visuals: tuple[Visual, ...]
    meshes: dict[int, Mesh]
    skipped: tuple[tuple[str, str], ...] = ()

    def visual(self, name: str) -> Visual:
        """The visual of that name (``KeyError`` if none)."""
        for v in self.visuals:
            if v.name == name:
                return v
        raise KeyError(name)


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, index: int, prefix: str) -> str:
    name = mujoco.mj_id2name(model, obj, index)
    return name if name else f"{prefix}{index}"


def _colour(rgba: NDArray[Any], matid: int, model: mujoco.MjModel) -> tuple[float, float, float, float]:
    value = tuple(float(x) for x in rgba)
    if matid >= 0 and np.allclose(value, DEFAULT_RGBA):
        value = tuple(float(x) for x in model.mat_rgba[matid])
    return value  # type: ignore[return-value]


def _shape(kind: ShapeKind, size: NDArray[Any], mesh_id: int = -1) -> Shape:
    s = (float(size[0]), float(size[1]), float(size[2]))
    if kind in ("cylinder", "capsule"):
        intrinsic = _rot_x_90()
    elif kind == "ellipsoid":
        intrinsic = np.diag([s[0], s[1], s[2], 1.0])
    else:
        intrinsic = np.eye(4)
    return Shape(kind=kind, size=s, mesh_id=mesh_id, intrinsic=intrinsic)


def mesh_data(model: mujoco.MjModel, mesh_id: int) -> Mesh:
    """The compiled vertices, normals and faces of one model mesh (in its geom's frame)."""
    v0, nv = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
    n0, nn = int(model.mesh_normaladr[mesh_id]), int(model.mesh_normalnum[mesh_id])
    f0, nf = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
    verts = np.asarray(model.mesh_vert[v0 : v0 + nv], dtype=np.float32)
    normals = np.asarray(model.mesh_normal[n0 : n0 + nn], dtype=np.float32)
    faces = np.asarray(model.mesh_face[f0 : f0 + nf], dtype=np.uint32)
    face_normals = np.asarray(model.mesh_facenormal[f0 : f0 + nf], dtype=np.uint32)
    if nn == nv and np.array_equal(faces, face_normals):
        return Mesh(verts, normals, faces)
    # normals indexed apart from positions: one vertex per face corner
    return Mesh(
        np.ascontiguousarray(verts[faces].reshape(-1, 3)),
        np.ascontiguousarray(normals[face_normals].reshape(-1, 3)),
        None,
    )


def scene_from_model(model: mujoco.MjModel) -> Scene:
    """Convert a compiled model into a :class:`Scene` (pure: reads the model, changes nothing).

    Args:
        model: The compiled MuJoCo model.

    Returns:
        The scene: one node per body that has a visible geom, one per visible site.
    """
    nodes: list[Node] = []
    body_node: dict[int, int] = {}
    visuals: list[Visual] = []
    meshes: dict[int, Mesh] = {}
    skipped: list[tuple[str, str]] = []
    for g in range(model.ngeom):
        name = _name(model, mujoco.mjtObj.mjOBJ_GEOM, g, "geom")
        body = int(model.geom_bodyid[g])
        if int(model.geom_group[g]) >= HIDDEN_GROUP or float(model.geom_rgba[g, 3]) == 0.0:
            continue
        if int(model.body_mocapid[body]) >= 0:
            continue
        kind = _GEOM_KINDS.get(int(model.geom_type[g]))
        if kind is None:
            skipped.append((name, f"geom type {int(model.geom_type[g])} is not drawn"))
            continue
        if body not in body_node:
            body_node[body] = len(nodes)
            nodes.append(Node(_name(model, mujoco.mjtObj.mjOBJ_BODY, body, "body"), "body", body))
        mesh_id = int(model.geom_dataid[g]) if kind == "mesh" else -1
        if mesh_id >= 0 and mesh_id not in meshes:
            meshes[mesh_id] = mesh_data(model, mesh_id)
        size = model.geom_size[g].copy()
        if kind == "plane":
            size = np.array([s if s > 0 else INFINITE_PLANE / 2 for s in size[:2]] + [size[2]])
        visuals.append(
            Visual(
                name=name,
                source="geom",
                index=g,
                node=body_node[body],
                local=pose_matrix(model.geom_pos[g], quat_matrix(model.geom_quat[g])),
                shape=_shape(kind, size, mesh_id),
                rgba=_colour(model.geom_rgba[g], int(model.geom_matid[g]), model),
            )
        )
    for s in range(model.nsite):
        if int(model.site_group[s]) >= HIDDEN_GROUP or float(model.site_rgba[s, 3]) == 0.0:
            continue
        kind = _GEOM_KINDS.get(int(model.site_type[s]))
        if kind is None or kind in ("mesh", "plane"):
            continue
        name = _name(model, mujoco.mjtObj.mjOBJ_SITE, s, "site")
        nodes.append(Node(name, "site", s))
        visuals.append(
            Visual(
                name=name,
                source="site",
                index=s,
                node=len(nodes) - 1,
                local=np.eye(4),
                shape=_shape(kind, model.site_size[s]),
                rgba=_colour(model.site_rgba[s], int(model.site_matid[s]), model),
            )
        )
    return Scene(tuple(nodes), tuple(visuals), meshes, tuple(skipped))


def node_poses(scene: Scene, data: mujoco.MjData) -> NDArray[np.float64]:
    """World poses ``(n_nodes, 4, 4)`` of the scene's nodes in a state after ``mj_kinematics``."""
    out = np.empty((len(scene.nodes), 4, 4))
    for i, node in enumerate(scene.nodes):
        if node.kind == "body":
            out[i] = pose_matrix(data.xpos[node.index], data.xmat[node.index])
        else:
            out[i] = pose_matrix(data.site_xpos[node.index], data.site_xmat[node.index])
    return out


def visual_world_pose(scene: Scene, poses: NDArray[np.float64], visual: Visual) -> NDArray[np.float64]:
    """A visual's world pose ``(4, 4)`` (without the shape's intrinsic) given node poses."""
    pose: NDArray[np.float64] = poses[visual.node] @ visual.local
    return pose
