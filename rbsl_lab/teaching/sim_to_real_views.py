"""Notebook 10 (sim to real): the Panda scene, a quick Panda agent, its exported graph, the switch.

Everything the notebook computes is here; the notebook calls and explains.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.viz.camera import Camera

#: A view of the Panda scene for the 3-D view and the frames (the viz default looks at the Fetch
#: scenes, which stand elsewhere in the world frame).
PANDA_CAMERA = Camera(lookat=(-0.1, 0.0, 0.05), distance=1.3, azimuth=150.0, elevation=-30.0)


def panda_frame(seed: int = 0, width: int = 480, height: int = 360) -> NDArray[np.uint8]:
    """An ``rgb_array`` frame ``(H, W, 3)`` of PandaPushObstacle after ``reset(seed)``."""
    import rbsl_lab

    env = rbsl_lab.envs.make("panda_push", render_mode="rgb_array", width=width, height=height)
    env.reset(seed=seed)
    frame = np.asarray(env.render(), dtype=np.uint8)
    env.close()
    return frame


def quick_panda_run(out: Path, preset: str = "smoke", seed: int = 0) -> Path:
    """Train an RbSL run on the shipped Panda data (mixture 0.5-0.5) into ``out`` and return it.

    The ``smoke`` preset takes ~20 s and learns nothing useful: enough to see the graph and the
    switch, not to push the block.
    """
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.train import train

    cfg = resolve_config("rbsl", "panda_push", "0.5-0.5", seed=seed, preset=preset)
    train(cfg, out)
    return out


def graph_ops(path: Path) -> list[tuple[str, int]]:
    """The exported graph's node types and how often each occurs, most frequent first."""
    import onnx

    model = onnx.load(str(path))
    return Counter(n.op_type for n in model.graph.node).most_common()


def switch_nodes(path: Path) -> list[str]:
    """The nodes that make eq. 5's decision: the comparison with ``limit`` and the selects after it."""
    import onnx

    model = onnx.load(str(path))
    out = []
    for n in model.graph.node:
        if n.op_type == "Greater" and "limit" in n.input:
            out.append(f"{n.op_type}({', '.join(n.input)}) -> {', '.join(n.output)}")
        elif n.op_type == "Where":
            out.append(f"{n.op_type}({', '.join(n.input)}) -> {', '.join(n.output)}")
    return out


def recovery_share_by_limit(path: Path, o: NDArray[Any], g: NDArray[Any], limits: list[float]) -> list[float]:
    """The share of states ``(N, obs_dim)``, goals ``(N, 3)`` on which pi_r acts, per graph limit."""
    from rbsl_lab.deploy import Controller

    shares = []
    for limit in limits:
        _, acted_by, _ = Controller(path, limit=limit).run(o, g)
        shares.append(float(acted_by.mean()))
    return shares
