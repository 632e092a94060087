"""Standalone HTML of an animation: meshcat's bundled viewer plus the commands, nothing else.

The page inlines meshcat's ``main.min.js`` (three.js and the viewer, ~0.85 MB) and the msgpack
commands of :mod:`rbsl_lab.viz.commands` as base64 strings decoded in order on load. It needs no
server, no open port and no network, so it works offline, attached to an e-mail, and from a
remote kernel (shown in an ``<iframe srcdoc>``). meshcat's own ``static_html()`` asks its server
subprocess for the same page; building it here skips the server (and its ports) altogether.

On top of the viewer the page shows a label: the playing episode's line, the step, which policy
acted and whether the step cost. ``FILE.html#t=1.5`` opens paused at 1.5 s (for screenshots and
for pointing at a moment).
"""

from __future__ import annotations

import base64
import html as html_lib
import importlib.util
import json
from pathlib import Path
from typing import Any

from rbsl_lab.viz.animation import Animation
from rbsl_lab.viz.camera import FETCH_CAMERA, Camera
from rbsl_lab.viz.commands import Command, pack, threejs_point


def viewer_js() -> str:
    """The bundled meshcat viewer script, read from the installed package without importing it.

    (Importing meshcat loads its zmq/tornado server module; the page needs only this file.)
    """
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("meshcat is not installed (pip install meshcat==0.3.2)")
    root = Path(next(iter(spec.submodule_search_locations)))
    return (root / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


def timeline(animation: Animation) -> dict[str, Any]:
    """What the label shows, per episode: start and end (seconds), label, per-step policy and cost."""
    eps = []
    for k, e in enumerate(animation.episodes):
        eps.append(
            {
                "start": animation.start_frame(k) * animation.dt,
                "end": animation.start_frame(k + 1) * animation.dt,
                "label": e.label,
                "steps": e.steps,
                "recovery": None if e.recovery is None else [bool(x) for x in e.recovery],
                "cost": [bool(c > 0.5) for c in e.cost],
            }
        )
    return {"dt": animation.dt, "episodes": eps}


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; overflow: hidden; background: linear-gradient(#eef1f5, #b8c0cb); }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#rbsl-label {{ position: absolute; left: 10px; bottom: 10px; max-width: 80vw; padding: 6px 10px;
  font: 14px/1.35 sans-serif; color: #111; background: rgba(255, 255, 255, 0.85); border-radius: 4px;
  pointer-events: none; }}
#rbsl-legend {{ position: absolute; left: 10px; top: 10px; padding: 4px 8px; font: 12px sans-serif;
  background: rgba(255, 255, 255, 0.75); border-radius: 4px; pointer-events: none; }}
.sw {{ display: inline-block; width: 18px; height: 4px; margin: 0 4px 2px 10px; vertical-align: middle; }}
.dot {{ display: inline-block; width: 9px; height: 9px; border-radius: 50%; margin: 0 4px 1px 10px;
  vertical-align: middle; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="rbsl-legend">{legend}</div>
<div id="rbsl-label"></div>
<script>
{viewer}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var rbslCommands = {commands};
rbslCommands.forEach(function (c) {{
  var s = atob(c), a = new Uint8Array(s.length);
  for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
  viewer.handle_command_bytearray(a);
}});
var rbslTimeline = {timeline};
viewer.controls.target.set({target});
viewer.controls.update();
var rbslHash = /t=([0-9.]+)/.exec(window.location.hash);
if (rbslHash) {{
  viewer.animator.pause();
  viewer.animator.seek(parseFloat(rbslHash[1]));
  viewer.animator.display_progress(parseFloat(rbslHash[1]));
}}
function rbslLabel() {{
  var acts = viewer.animator.actions, t = 0;
  for (var i = 0; i < acts.length; i++) t = Math.max(t, acts[i].time);
  var eps = rbslTimeline.episodes, e = eps[0];
  for (var k = 0; k < eps.length; k++) if (t >= eps[k].start - 1e-6) e = eps[k];
  var step = Math.min(e.steps, Math.max(0, Math.round((t - e.start) / rbslTimeline.dt)));
  var text = e.label + " | step " + step + "/" + e.steps;
  if (step < e.steps) {{
    if (e.recovery !== null) text += e.recovery[step] ? " | pi_r acts" : " | pi_g acts";
    if (e.cost[step]) text += " | cost 1";
  }}
  document.getElementById("rbsl-label").textContent = text;
}}
rbslLabel();
setInterval(rbslLabel, 100);
</script>
</body>
</html>
"""


def _legend(animation: Animation) -> str:
    from rbsl_lab.viz.animation import COST_COLOUR, DATA_COLOUR, GOAL_COLOUR, RECOVERY_COLOUR

    def swatch(rgb: tuple[float, float, float], text: str) -> str:
        r, g, b = (round(c * 255) for c in rgb)
        return f'<span class="sw" style="background: rgb({r}, {g}, {b})"></span>{text}'

    items = []
    if any(e.from_dataset for e in animation.episodes):
        items.append(swatch(DATA_COLOUR, "dataset's policy acted"))
    if any(not e.from_dataset for e in animation.episodes):
        items.append(swatch(GOAL_COLOUR, "pi_g acted"))
    if any(e.recovery is not None for e in animation.episodes):
        items.append(swatch(RECOVERY_COLOUR, "pi_r acted"))
    items.append(swatch(COST_COLOUR, "step cost"))
    from rbsl_lab.viz.commands import MARKER_COLOUR

    r, g, b = (MARKER_COLOUR >> 16) & 255, (MARKER_COLOUR >> 8) & 255, MARKER_COLOUR & 255
    dot = f'<span class="dot" style="background: rgb({r}, {g}, {b})"></span>the point now'
    return "path of the tested point, so far:" + "".join(items) + dot


def standalone_html(
    commands: list[Command], animation: Animation, camera: Camera = FETCH_CAMERA, title: str = "rbsl_lab"
) -> str:
    """The page for ``commands`` (from :func:`rbsl_lab.viz.commands.animation_commands`).

    Args:
        commands: meshcat commands, applied in order.
        animation: The animation they show (for the label's timeline and the legend).
        camera: The view (the orbit controls' target is set to its ``lookat``).
        title: The page title.
    """
    encoded = [base64.b64encode(b).decode("ascii") for b in pack(commands)]
    return _PAGE.format(
        title=html_lib.escape(title),
        legend=_legend(animation),
        viewer=viewer_js().replace("</script", "<\\/script"),
        commands=json.dumps(encoded),
        timeline=json.dumps(timeline(animation)).replace("</", "<\\/"),
        target=", ".join(f"{v:.6f}" for v in threejs_point(camera.lookat)),
    )


class NotebookView:
    """An animation page shown in a notebook cell through ``<iframe srcdoc>`` (no server, no port).

    Args:
        page: The standalone HTML.
        height: Cell height in pixels.
    """

    def __init__(self, page: str, height: int = 480) -> None:
        self.page = page
        self.height = height

    def _repr_html_(self) -> str:
        doc = html_lib.escape(self.page, quote=True)
        return (
            f'<iframe srcdoc="{doc}" style="width: 100%; height: {self.height}px; border: none" '
            'sandbox="allow-scripts"></iframe>'
        )
