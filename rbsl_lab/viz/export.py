"""Pictures of stored episodes as files: standalone HTML, a GIF or a PNG strip; and in notebooks.

``render_file(episodes, out)`` picks the format from the suffix (``.html``, ``.gif``, ``.png``),
refuses to overwrite an existing file unless ``force``, and writes atomically (temp + rename).
:func:`show` returns an object a notebook displays inline (no server, works on remote kernels);
:func:`rbsl_lab.viz.live.serve` is the live meshcat server, only when asked for.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rbsl_lab.errors import RbslError
from rbsl_lab.paths import atomic_write_bytes
from rbsl_lab.viz.animation import Animation, animate, episodes_camera
from rbsl_lab.viz.camera import Camera
from rbsl_lab.viz.commands import animation_commands
from rbsl_lab.viz.episodes import Episode
from rbsl_lab.viz.html import NotebookView, standalone_html

#: Output formats by suffix.
FORMATS: tuple[str, ...] = (".html", ".gif", ".png")


class OutputError(RbslError, ValueError):
    """An output path that cannot be written as asked (unknown format, exists without force)."""


#: Width over height of the pictures a page is framed for (a browser window, a notebook cell).
PAGE_ASPECT = 4 / 3


def page(animation: Animation, camera: Camera | None = None, title: str | None = None) -> str:
    """The standalone HTML of an animation (see :mod:`rbsl_lab.viz.html`).

    The default view frames the table, the paths and the goals from the side
    (:func:`~rbsl_lab.viz.animation.episodes_camera`).
    """
    name = title or f"rbsl_lab: {animation.task}, {len(animation.episodes)} episode(s)"
    if camera is None:
        camera = episodes_camera(animation.episodes, aspect=PAGE_ASPECT)
    return standalone_html(animation_commands(animation, camera), animation, camera, name)


def show(episodes: list[Episode], height: int = 480, camera: Camera | None = None) -> NotebookView:
    """Episodes as an inline 3-D view for a notebook (an ``<iframe srcdoc>``: no server, no port)."""
    return NotebookView(page(animate(episodes), camera), height)


def check_output(out: Path, force: bool) -> str:
    """The format of ``out`` (its suffix); refuses unknown formats and existing files without ``force``."""
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise OutputError(f"{out}: unknown output format {out.suffix or '(none)'!r}; valid: {', '.join(FORMATS)}")
    if out.exists() and not force:
        raise OutputError(f"{out}: already exists (use --force to overwrite)")
    if out.exists() and out.is_dir():
        raise OutputError(f"{out}: is a directory")
    from rbsl_lab.paths import check_file_target

    check_file_target(out, "--out")
    return suffix


def frame_count(episodes: list[Episode], suffix: str) -> int:
    """How many MuJoCo frames :func:`render_file` renders for ``suffix`` (0 for HTML)."""
    from rbsl_lab.viz.frames import strip_steps

    if suffix == ".gif":
        return sum(e.steps + 1 for e in episodes)
    if suffix == ".png":
        return sum(len(strip_steps(e)) for e in episodes)
    return 0


def render_file(
    episodes: list[Episode],
    out: Path,
    force: bool = False,
    camera: Camera | None = None,
    on_frame: Callable[[], None] | None = None,
) -> Path:
    """Write episodes to ``out``: ``.html`` (3-D, animated), ``.gif`` (MuJoCo frames) or ``.png`` (a strip).

    Args:
        episodes: Episodes of one task, shown in sequence.
        out: The output file; its suffix picks the format.
        force: Overwrite an existing file.
        camera: The view (default: the episodes' own, :func:`~rbsl_lab.viz.animation.episodes_camera`).
        on_frame: Called after each MuJoCo frame of a GIF or PNG (progress; see :func:`frame_count`).

    Returns:
        ``out``.
    """
    suffix = check_output(out, force)
    if suffix == ".html":
        atomic_write_bytes(out, page(animate(episodes), camera).encode("utf-8"))
    else:
        from rbsl_lab.viz.frames import gif_bytes, strip_png_bytes

        if suffix == ".gif":
            data = gif_bytes(episodes, camera, on_frame=on_frame)
        else:
            data = strip_png_bytes(episodes, camera, on_frame=on_frame)
        atomic_write_bytes(out, data)
    return out
