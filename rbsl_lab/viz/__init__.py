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
