"""The meshcat sink: a :class:`~rbsl_lab.viz.scene.Scene` and an animation as meshcat commands.

Each command is the dict meshcat's viewer decodes (``set_object`` with three.js JSON,
``set_transform``, ``set_property``, ``set_animation``), made of plain Python values (umsgpack
rejects numpy scalars) and typed arrays as msgpack extensions. The same list feeds the
standalone HTML (:mod:`rbsl_lab.viz.html`) and a live meshcat server.

Tree (``ROOT`` = ``/rbsl``)::

    /rbsl/bodies/<body>            animated: the body's world pose per frame
    /rbsl/bodies/<body>/<geom>     fixed: the geom's pose in the body frame; the object's own
                                   matrix is the shape's intrinsic (y-to-z turn, ellipsoid radii)
    /rbsl/sites/<site>             animated: the site's world pose (the goal moves per episode)
    /rbsl/sites/<site>/shape       the site's shape
    /rbsl/paths/<k>/<t>            episode k's path segment of step t (s_t -> s_{t+1}): it appears
                                   when s_{t+1} is shown and stays until episode k ends, so the
                                   path grows with the episode
    /rbsl/paths/marker             animated: the tested point now (the growing path's head)
    /rbsl/paths/marker/shape       its sphere

Every clip of the animation spans the whole sequence (its first key at 0, its last at the last
episode's hold key, and an explicit ``duration``): meshcat gives each clip its own loop, so a
clip that ended earlier (the visibility of a path at the last episode's start) would restart on
its own and show the first episode's path while the last one plays.

Matrices go out column-major (three.js ``Matrix4.fromArray``), both in ``set_transform`` and in
an object's ``matrix``. Geometry UUIDs derive from the paths, so the same input gives the same
bytes. Mesh data goes out once, in its geom's ``set_object``; frames carry only node poses.
(Two geoms sharing one mesh would each carry it: three.js JSON shares geometry only within one
``set_object``. No Fetch mesh is shared.)
"""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np
import umsgpack
from numpy.typing import NDArray

from rbsl_lab.viz.animation import Animation, step_colours
from rbsl_lab.viz.camera import Camera
from rbsl_lab.viz.scene import Mesh, Scene, Shape, Visual

ROOT = "/rbsl"

#: Radius of the drawn path tube, metres.
PATH_RADIUS = 0.006

#: Radius and colour of the marker on the tested point (the head of the growing path).
MARKER_RADIUS = 0.014
MARKER_COLOUR = 0xFF00C8

_NS = uuid.UUID("6f1c6c8e-3b1e-4d55-9d51-1c3f7a0c2b10")
_TYPED = {np.dtype(np.float32): ("Float32Array", 0x17), np.dtype(np.uint32): ("Uint32Array", 0x16)}

Command = dict[str, Any]


def _uid(*parts: str) -> str:
    return str(uuid.uuid5(_NS, "/".join(parts)))


def column_major(matrix: NDArray[Any]) -> list[float]:
    """A 4x4 matrix as the 16 floats three.js reads (column-major)."""
    return [float(x) for x in np.asarray(matrix, dtype=np.float64).T.reshape(-1)]


def _typed(array: NDArray[Any], item_size: int) -> dict[str, Any]:
    a = np.ascontiguousarray(array)
    name, code = _TYPED[a.dtype]
    return {"itemSize": item_size, "type": name, "array": umsgpack.Ext(code, a.tobytes()), "normalized": False}


def _hex(rgb: Any) -> int:
    r, g, b = (round(max(0.0, min(1.0, float(c))) * 255) for c in list(rgb)[:3])
    return (r << 16) | (g << 8) | b


def body_path(name: str) -> str:
    """The meshcat path of a body node."""
    return f"{ROOT}/bodies/{name}"


def site_path(name: str) -> str:
    """The meshcat path of a site node."""
    return f"{ROOT}/sites/{name}"


def node_path(scene: Scene, i: int) -> str:
    """The meshcat path of the scene's node ``i``."""
    node = scene.nodes[i]
    return body_path(node.name) if node.kind == "body" else site_path(node.name)


def visual_path(scene: Scene, visual: Visual) -> str:
    """The meshcat path of a visual (geoms below their body; a site's visual is its node)."""
    base = node_path(scene, visual.node)
    return f"{base}/{visual.name}" if visual.source == "geom" else f"{base}/shape"


def _capsule_profile(radius: float, half: float, n: int = 8) -> list[dict[str, float]]:
    """Lathe points (x = radius from the axis, y along it) of a capsule, bottom to top."""
    points = []
    for i in range(n + 1):  # bottom cap
        a = -np.pi / 2 + np.pi / 2 * i / n
        points.append({"x": float(radius * np.cos(a)), "y": float(-half + radius * np.sin(a))})
    for i in range(n + 1):  # top cap
        a = np.pi / 2 * i / n
        points.append({"x": float(radius * np.cos(a)), "y": float(half + radius * np.sin(a))})
    return points


def geometry_json(shape: Shape, meshes: dict[int, Mesh], uid: str) -> dict[str, Any]:
    """three.js JSON of a shape's canonical geometry (before :attr:`Shape.intrinsic`)."""
    sx, sy, sz = shape.size
    if shape.kind == "box":
        return {"uuid": uid, "type": "BoxGeometry", "width": 2 * sx, "height": 2 * sy, "depth": 2 * sz}
    if shape.kind == "sphere":
        return {"uuid": uid, "type": "SphereGeometry", "radius": sx, "widthSegments": 24, "heightSegments": 16}
    if shape.kind == "ellipsoid":
        return {"uuid": uid, "type": "SphereGeometry", "radius": 1.0, "widthSegments": 24, "heightSegments": 16}
    if shape.kind == "cylinder":
        return {
            "uuid": uid,
            "type": "CylinderGeometry",
            "radiusTop": sx,
            "radiusBottom": sx,
            "height": 2 * sy,
            "radialSegments": 32,
        }
    if shape.kind == "capsule":
        return {"uuid": uid, "type": "LatheGeometry", "points": _capsule_profile(sx, sy), "segments": 24}
    if shape.kind == "plane":
        return {"uuid": uid, "type": "PlaneGeometry", "width": 2 * sx, "height": 2 * sy}
    mesh = meshes[shape.mesh_id]
    data: dict[str, Any] = {
        "attributes": {"position": _typed(mesh.vertices, 3), "normal": _typed(mesh.normals, 3)},
    }
    if mesh.faces is not None:
        data["index"] = _typed(mesh.faces.reshape(-1), 1)
    return {"uuid": uid, "type": "BufferGeometry", "data": data}


def material_json(rgba: tuple[float, ...], uid: str, double_sided: bool = False) -> dict[str, Any]:
    """A Phong material of that colour; translucent (no depth writes) when alpha < 1."""
    alpha = float(rgba[3])
    out: dict[str, Any] = {"uuid": uid, "type": "MeshPhongMaterial", "color": _hex(rgba), "shininess": 30}
    if alpha < 1.0:
        out.update(transparent=True, opacity=alpha, depthWrite=False)
    if double_sided:
        out["side"] = 2
    return out


def _object(geometry: dict[str, Any], material: dict[str, Any], matrix: NDArray[Any], uid: str) -> dict[str, Any]:
    return {
        "metadata": {"version": 4.5, "type": "Object"},
        "geometries": [geometry],
        "materials": [material],
        "object": {
            "uuid": uid,
            "type": "Mesh",
            "geometry": geometry["uuid"],
            "material": material["uuid"],
            "matrix": column_major(matrix),
        },
    }


def set_transform(path: str, matrix: NDArray[Any]) -> Command:
    """A ``set_transform`` command (column-major matrix)."""
    return {"type": "set_transform", "path": path, "matrix": column_major(matrix)}


def set_property(path: str, key: str, value: Any) -> Command:
    """A ``set_property`` command (``value`` must be plain Python)."""
    return {"type": "set_property", "path": path, "property": key, "value": value}


def scene_commands(scene: Scene) -> list[Command]:
    """``set_object`` and fixed ``set_transform`` of every visual (meshes sent once each)."""
    out: list[Command] = []
    for v in scene.visuals:
        path = visual_path(scene, v)
        geom = geometry_json(v.shape, scene.meshes, _uid(path, "geometry"))
        mat = material_json(v.rgba, _uid(path, "material"), double_sided=v.shape.kind == "plane")
        out.append({"type": "set_object", "path": path, "object": _object(geom, mat, v.shape.intrinsic, _uid(path))})
        if v.source == "geom":
            out.append(set_transform(path, v.local))
    return out


def pose_commands(scene: Scene, poses: NDArray[np.float64]) -> list[Command]:
    """``set_transform`` of every node to one frame's poses ``(n_nodes, 4, 4)``."""
    return [set_transform(node_path(scene, i), poses[i]) for i in range(len(scene.nodes))]


def tube_mesh(
    points: NDArray[Any], colours: NDArray[Any], radius: float = PATH_RADIUS, sides: int = 6
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """A polyline as a tube of prisms, one per segment, coloured per segment.

    Args:
        points: Path points ``(T+1, 3)``.
        colours: RGB per segment ``(T, 3)``.
        radius: Tube radius.
        sides: Sides of each prism.

    Returns:
        ``(vertices, colours)``, both ``(6 * sides * segments, 3)`` float32: a non-indexed
        triangle list and its per-vertex colours; segments shorter than 1e-6 m are skipped.
    """
    verts: list[NDArray[np.float64]] = []
    cols: list[NDArray[np.float64]] = []
    ring = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    for t in range(len(points) - 1):
        p0, p1 = np.asarray(points[t], np.float64), np.asarray(points[t + 1], np.float64)
        d = p1 - p0
        length = float(np.linalg.norm(d))
        if length < 1e-6:
            continue
        d /= length
        a = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(d, a)
        offsets = radius * (np.cos(ring)[:, None] * a + np.sin(ring)[:, None] * b)
        for j in range(sides):
            k = (j + 1) % sides
            q00, q01, q10, q11 = p0 + offsets[j], p0 + offsets[k], p1 + offsets[j], p1 + offsets[k]
            verts.extend([q00, q10, q11, q00, q11, q01])
            cols.extend([colours[t]] * 6)
    if not verts:
        return np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32)
    return np.asarray(verts, np.float32), np.asarray(cols, np.float32)


def segment_path(k: int, t: int) -> str:
    """The meshcat path of episode ``k``'s path segment of step ``t``."""
    return f"{ROOT}/paths/{k}/{t}"


MARKER_PATH = f"{ROOT}/paths/marker"


def path_commands(animation: Animation) -> list[Command]:
    """One tube per step and episode (coloured by :func:`step_colours`), all hidden; the marker.

    The animation (:func:`animation_command`) shows each segment from its step on, so the path
    grows; a segment too short to draw (the point did not move) gets no object.
    """
    out: list[Command] = []
    for k, episode in enumerate(animation.episodes):
        colours = step_colours(episode)
        for t in range(episode.steps):
            verts, cols = tube_mesh(episode.point[t : t + 2], colours[t : t + 1])
            if not len(verts):
                continue
            path = segment_path(k, t)
            geom = {
                "uuid": _uid(path, "geometry"),
                "type": "BufferGeometry",
                "data": {"attributes": {"position": _typed(verts, 3), "color": _typed(cols, 3)}},
            }
            mat = {"uuid": _uid(path, "material"), "type": "MeshBasicMaterial", "color": 0xFFFFFF, "vertexColors": True}
            mat["side"] = 2
            out.append({"type": "set_object", "path": path, "object": _object(geom, mat, np.eye(4), _uid(path))})
            out.append(set_property(path, "visible", False))
    sphere: dict[str, Any] = {
        "uuid": _uid(MARKER_PATH, "geometry"),
        "type": "SphereGeometry",
        "radius": MARKER_RADIUS,
        "widthSegments": 16,
        "heightSegments": 12,
    }
    paint: dict[str, Any] = {"uuid": _uid(MARKER_PATH, "material"), "type": "MeshBasicMaterial", "color": MARKER_COLOUR}
    paint.update(depthTest=False, transparent=True, opacity=0.95)  # drawn last, over the block it sits in
    shape = f"{MARKER_PATH}/shape"  # the node moves (as a body's), its child is the sphere
    out.append({"type": "set_object", "path": shape, "object": _object(sphere, paint, np.eye(4), _uid(shape))})
    first = np.eye(4)
    first[:3, 3] = animation.episodes[0].point[0]
    out.append(set_transform(MARKER_PATH, first))
    return out


def drawn_segments(animation: Animation) -> list[tuple[int, int]]:
    """``(episode, step)`` of every path segment :func:`path_commands` draws."""
    return [
        (k, t)
        for k, e in enumerate(animation.episodes)
        for t in range(e.steps)
        if float(np.linalg.norm(e.point[t + 1] - e.point[t])) >= 1e-6
    ]


def _quaternion_xyzw(rot: NDArray[Any]) -> list[float]:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=np.float64).reshape(9))
    return [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


def frame_times(animation: Animation) -> list[list[float]]:
    """Per episode, the key times (in frames) of its states ``s_0 .. s_T`` plus its hold key."""
    out = []
    for k, p in enumerate(animation.poses):
        start = animation.start_frame(k)
        times = [float(start + t) for t in range(p.shape[0])]
        end = animation.start_frame(k + 1)
        times.append(float(end) - 0.01)  # hold the last state, then jump to the next episode
        out.append(times)
    return out


def end_time(animation: Animation) -> float:
    """The last key time (in frames) of every clip: the last episode's hold key."""
    return frame_times(animation)[-1][-1]


def segment_visibility(animation: Animation, k: int, t: int) -> tuple[list[float], list[bool]]:
    """Key times (frames) and values of the visibility of episode ``k``'s segment of step ``t``.

    Hidden until ``s_{t+1}`` is shown (frame ``start_k + t + 1``), shown until episode ``k + 1``
    starts, hidden after; keys at 0 and at :func:`end_time` so the clip spans the sequence.
    """
    end = end_time(animation)
    on = float(animation.start_frame(k) + t + 1)
    off = float(animation.start_frame(k + 1))
    if off < end:
        return [0.0, on, off, end], [False, True, False, False]
    return [0.0, on, end], [False, True, True]


def animation_command(animation: Animation, play: bool = True, repetitions: int = 1000) -> Command:
    """The ``set_animation`` command: node poses per frame, the growing paths, the marker.

    Nodes that never move get no track (their ``set_transform`` suffices). Every clip starts at
    0 and ends at :func:`end_time` with the same explicit ``duration``, so all loop together.
    """
    scene = animation.scene
    times = frame_times(animation)
    all_times = [t for ts in times for t in ts]
    end = all_times[-1]
    duration = end / animation.fps  # seconds (three.js scales the key times by 1 / fps, not the duration)
    clips = []

    def clip(path: str, tracks: list[dict[str, Any]]) -> None:
        body = {"fps": animation.fps, "name": "default", "duration": duration, "tracks": tracks}
        clips.append({"path": path, "clip": body})

    stacked = np.concatenate([np.concatenate([p, p[-1:]]) for p in animation.poses])  # with hold keys
    for i in range(len(scene.nodes)):
        poses = stacked[:, i]
        if np.allclose(poses, poses[0], atol=1e-12):
            continue
        pos = [float(x) for x in poses[:, :3, 3].reshape(-1)]
        quat = [x for m in poses for x in _quaternion_xyzw(m[:3, :3])]
        clip(
            node_path(scene, i),
            [
                {"name": ".position", "type": "vector3", "times": all_times, "values": pos},
                {"name": ".quaternion", "type": "quaternion", "times": all_times, "values": quat},
            ],
        )
    for k, t in drawn_segments(animation):
        keys_t, keys_v = segment_visibility(animation, k, t)
        clip(segment_path(k, t), [{"name": ".visible", "type": "boolean", "times": keys_t, "values": keys_v}])
    points = np.concatenate([np.concatenate([e.point, e.point[-1:]]) for e in animation.episodes])
    marker = [float(x) for x in points.reshape(-1)]
    clip(MARKER_PATH, [{"name": ".position", "type": "vector3", "times": all_times, "values": marker}])
    return {
        "type": "set_animation",
        "animations": clips,
        "options": {"play": play, "repetitions": repetitions},
        "path": "",
    }


def threejs_point(p: Any) -> list[float]:
    """A MuJoCo world point in the coordinates of meshcat's three.js scene (y up): ``(x, z, -y)``."""
    x, y, z = (float(v) for v in p)
    return [x, z, -y]


def view_commands(camera: Camera) -> list[Command]:
    """The camera placed at ``camera``; meshcat's grid, axes and background hidden.

    meshcat's orbit controls look at the three.js origin; a page also moves their target to
    ``camera.lookat`` (:mod:`rbsl_lab.viz.html`), which commands cannot do. With the background
    hidden the canvas is transparent and the page's own background shows.
    """
    cam = "/Cameras/default/rotated/<object>"
    return [
        set_property(cam, "position", threejs_point(camera.position)),
        set_property(cam, "fov", float(camera.fovy)),
        set_property("/Grid", "visible", False),
        set_property("/Axes", "visible", False),
        set_property("/Background", "visible", False),
    ]


def animation_commands(animation: Animation, camera: Camera, play: bool = True) -> list[Command]:
    """Everything for one animation, in order: view, shapes, paths, first frame, then the animation."""
    return [
        *view_commands(camera),
        *scene_commands(animation.scene),
        *path_commands(animation),
        *pose_commands(animation.scene, animation.poses[0][0]),
        animation_command(animation, play=play),
    ]


def pack(commands: list[Command]) -> list[bytes]:
    """Each command as the msgpack bytes meshcat's viewer decodes."""
    return [umsgpack.packb(c) for c in commands]
