"""Stored episodes through MuJoCo's own renderer: frames, a GIF and a PNG strip (for slides).

Each frame is the stored ``qpos`` of one step, with the episode's goal and obstacle placed in
the model, rendered offscreen (``MUJOCO_GL=egl``) from the episodes' own view
(:func:`~rbsl_lab.viz.animation.episodes_camera`).
The tested point's path so far is drawn into the scene as capsules coloured like the 3-D view's
(:func:`~rbsl_lab.viz.animation.step_colours`), and the label is written along the bottom.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Iterator
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np
from numpy.typing import NDArray

from rbsl_lab.viz.animation import HOLD_SECONDS, step_colours
from rbsl_lab.viz.camera import Camera
from rbsl_lab.viz.episodes import Episode, apply_layout, layout_ids, task_dt, task_model

#: Width of the drawn path, metres.
PATH_WIDTH = 0.008


def _free_camera(camera: Camera) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = camera.lookat
    cam.distance = camera.distance
    cam.azimuth = camera.azimuth
    cam.elevation = camera.elevation
    return cam


def _add_path(scene: mujoco.MjvScene, points: NDArray[np.float64], colours: NDArray[np.float64]) -> None:
    for t in range(len(points) - 1):
        if scene.ngeom >= scene.maxgeom:
            return
        if np.linalg.norm(points[t + 1] - points[t]) < 1e-6:
            continue
        geom = scene.geoms[scene.ngeom]
        rgba = np.array([*colours[t], 1.0], dtype=np.float32)
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9), rgba)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, PATH_WIDTH, points[t], points[t + 1])
        scene.ngeom += 1


def episode_frames(
    episodes: list[Episode],
    camera: Camera | None = None,
    width: int = 480,
    height: int = 480,
    steps: dict[int, set[int]] | None = None,
) -> Iterator[tuple[int, int, NDArray[np.uint8]]]:
    """Render the stored states of the episodes.

    Args:
        episodes: Episodes of one task.
        camera: The view (default: :func:`~rbsl_lab.viz.animation.episodes_camera` of the episodes).
        width: Frame width in pixels.
        height: Frame height in pixels.
        steps: Per episode number, the steps to render (default: all, ``0 .. T``).

    Yields:
        ``(episode number, step, frame (height, width, 3) uint8)`` for steps ``0 .. T``.
    """
    model = task_model(episodes[0].task)
    model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
    model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
    ids = layout_ids(model)
    data = mujoco.MjData(model)
    if camera is None:
        from rbsl_lab.viz.animation import episodes_camera

        camera = episodes_camera(episodes)
    cam = _free_camera(camera)
    renderer = mujoco.Renderer(model, height=height, width=width)
    try:
        for k, ep in enumerate(episodes):
            apply_layout(model, data, ids, ep.obstacle, ep.goal)
            colours = step_colours(ep)
            for t in range(ep.qpos.shape[0]):
                if steps is not None and t not in steps.get(k, set()):
                    continue
                data.qpos[:] = ep.qpos[t]
                mujoco.mj_forward(model, data)
                renderer.update_scene(data, camera=cam)
                _add_path(renderer.scene, ep.point[: t + 1], colours[:t])
                yield k, t, renderer.render().copy()
    finally:
        renderer.close()


#: Caption height as a share of the frame's height (~19 px on a 480-pixel GIF).
CAPTION_SHARE = 0.04


def _caption_font(text: str, width: int, height: int) -> object:
    """PIL's scalable default font, at most :data:`CAPTION_SHARE` of ``height`` tall, that fits ``text`` on one line."""
    from PIL import ImageFont

    size = max(10, round(height * CAPTION_SHARE))
    while True:
        font = ImageFont.load_default(size=size)
        if size <= 10 or font.getlength(text) <= width - 10:
            return font
        size -= 1


def _labelled(frame: NDArray[np.uint8], text: str) -> object:
    """The frame with ``text`` on one line along the bottom, on a white band (readable when scaled down)."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(frame)
    draw = ImageDraw.Draw(img)
    font: Any = _caption_font(text, img.width, img.height)
    _, top, _, bottom = draw.textbbox((0, 0), text, font=font)
    h = bottom - top + 8
    draw.rectangle([0, img.height - h, img.width, img.height], fill=(255, 255, 255))
    draw.text((5, img.height - h + 4 - top), text, fill=(0, 0, 0), font=font)
    return img


def _step_text(ep: Episode, t: int) -> str:
    """The caption, one line: the episode and its outcome, the step, the acting policy and the step's cost.

    (The episode's full label, with its source and cost return, is the 3-D page's; a GIF shown
    on a slide needs a short line at a size that stays readable.)
    """
    source = "data" if ep.from_dataset else "eval"
    parts = [f"{source} ep {ep.index}: {'success' if ep.success else 'failure'}", f"step {t}/{ep.steps}"]
    if t < ep.steps:
        if ep.recovery is not None:
            parts.append("pi_r acts" if ep.recovery[t] else "pi_g acts")
        if ep.cost[t] > 0.5:
            parts.append("cost 1")
    return " | ".join(parts)


def gif_bytes(
    episodes: list[Episode],
    camera: Camera | None = None,
    size: int = 480,
    on_frame: Callable[[], None] | None = None,
) -> bytes:
    """An animated GIF of the episodes: one frame per step at the env's ``dt``, each end held.

    Args:
        episodes: Episodes of one task.
        camera: The view (default: :func:`~rbsl_lab.viz.animation.episodes_camera` of the episodes).
        size: Frame width and height in pixels.
        on_frame: Called after each rendered frame (progress).
    """
    dt_ms = round(task_dt(episodes[0].task) * 1000)
    hold_ms = round(HOLD_SECONDS * 1000)
    images, durations = [], []
    for k, t, frame in episode_frames(episodes, camera, size, size):
        images.append(_labelled(frame, _step_text(episodes[k], t)))
        durations.append(hold_ms if t == episodes[k].steps else dt_ms)
        if on_frame is not None:
            on_frame()
    buf = io.BytesIO()
    first = images[0]
    first.save(buf, format="GIF", save_all=True, append_images=images[1:], duration=durations, loop=0)  # type: ignore[attr-defined]
    return buf.getvalue()


def strip_steps(episode: Episode, shots: int = 6) -> set[int]:
    """The ``shots`` evenly spaced steps of a strip, first and last included."""
    return set(np.linspace(0, episode.steps, shots).round().astype(int).tolist())


def strip_png_bytes(
    episodes: list[Episode],
    camera: Camera | None = None,
    size: int = 320,
    shots: int = 6,
    on_frame: Callable[[], None] | None = None,
) -> bytes:
    """A PNG with one row per episode of ``shots`` evenly spaced steps (the last one included).

    Args:
        episodes: Episodes of one task.
        camera: The view (default: :func:`~rbsl_lab.viz.animation.episodes_camera` of the episodes).
        size: Width and height of each shot in pixels.
        shots: Shots per episode.
        on_frame: Called after each rendered shot (progress).
    """
    from PIL import Image

    rows: dict[int, list[object]] = {}
    wanted = {k: strip_steps(ep, shots) for k, ep in enumerate(episodes)}
    for k, t, frame in episode_frames(episodes, camera, size, size, steps=wanted):
        rows.setdefault(k, []).append(_labelled(frame, _step_text(episodes[k], t)))
        if on_frame is not None:
            on_frame()
    width = max(len(r) for r in rows.values()) * size
    sheet = Image.new("RGB", (width, size * len(rows)), (255, 255, 255))
    for k, row in rows.items():
        for j, img in enumerate(row):
            sheet.paste(img, (j * size, k * size))  # type: ignore[arg-type]
    buf = io.BytesIO()
    sheet.save(buf, format="PNG")
    return buf.getvalue()
