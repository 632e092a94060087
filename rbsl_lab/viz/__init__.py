"""See it: MuJoCo scenes in meshcat, animated stored episodes, offline HTML, GIFs and figures.

Never imported by ``import rbsl_lab`` (it pulls in meshcat's viewer and plotly); notebooks and
``rbsl-lab render|plot`` import it. The pieces, in the order data flows:

* :mod:`~rbsl_lab.viz.scene`: a MuJoCo model -> a viewer-independent tree of shapes and poses;
* :mod:`~rbsl_lab.viz.episodes`: stored episodes of a run (as stored) or a dataset (replayed);
* :mod:`~rbsl_lab.viz.animation`: node poses per frame, path colours;
* :mod:`~rbsl_lab.viz.commands`: the meshcat sink (three.js JSON commands);
* :mod:`~rbsl_lab.viz.html`, :mod:`~rbsl_lab.viz.export`, :mod:`~rbsl_lab.viz.live`: standalone
  HTML, notebook display, files, the live server;
* :mod:`~rbsl_lab.viz.frames`: MuJoCo's own renderer (GIF, PNG strip);
* :mod:`~rbsl_lab.viz.figures`: plotly figures (learning curves, trade-off, weights, Q_C map,
  switching timeline).
"""

from __future__ import annotations

import os

# Headless offscreen rendering unless the user chose otherwise; must precede the first mujoco import.
os.environ.setdefault("MUJOCO_GL", "egl")

#: What MuJoCo 3 accepts for ``MUJOCO_GL`` on Linux (``mujoco/rendering/classic/gl_context.py``).
GL_BACKENDS: tuple[str, ...] = ("egl", "osmesa", "glx", "glfw", "enable", "enabled", "on", "true", "1", "")
_GL_OFF: tuple[str, ...] = ("disable", "disabled", "off", "false", "0")


def check_gl_backend() -> None:
    """Refuse a ``MUJOCO_GL`` that ``import mujoco`` would die on, in one line, before any work.

    MuJoCo reads the variable when it is first imported and raises a ``RuntimeError`` from deep
    inside its rendering module for a value it does not know; a command checks it first instead.

    Raises:
        InvalidOptionError: naming the value and the valid ones.
    """
    from rbsl_lab.errors import InvalidOptionError

    value = os.environ.get("MUJOCO_GL", "")
    if value.lower().strip() not in GL_BACKENDS + _GL_OFF:
        raise InvalidOptionError(
            f"MUJOCO_GL={value!r} is not a MuJoCo rendering backend; "
            "valid: egl (headless, the default), osmesa, glx, glfw"
        )
