"""``import rbsl_lab`` stays light and quiet: no UI toolkits, no MuJoCo, no torch, nothing on stderr."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("textual", "meshcat", "ipywidgets", "mujoco", "torch", "plotly", "kaleido", "rbsl_lab.viz")


def run_python(code: str) -> subprocess.CompletedProcess[str]:
    # the user's environment, as inherited (conftest sets MUJOCO_GL=egl)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)


def test_import_loads_no_heavy_modules_and_prints_nothing() -> None:
    code = (
        "import sys, json\n"
        "import rbsl_lab\n"
        f"print(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))\n"
        "import gymnasium as gym\n"
        "print(json.dumps(sorted(k for k in gym.registry if k.startswith('rbsl_lab/'))))\n"
    )
    proc = run_python(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    loaded_line, ids_line = proc.stdout.strip().splitlines()
    loaded = json.loads(loaded_line)
    assert loaded == dict.fromkeys(HEAVY, False), f"loaded at import: {[m for m, v in loaded.items() if v]}"
    assert json.loads(ids_line) == sorted(
        [
            *(f"rbsl_lab/Fetch{t}Obstacle-v0" for t in ("Reach", "Push", "PickAndPlace", "Slide")),
            "rbsl_lab/PandaPushObstacle-v0",
        ]
    )


def test_making_an_env_prints_nothing() -> None:
    """The gymnasium_robotics import notice is dropped; making and stepping an env is silent."""
    code = (
        "import numpy as np, rbsl_lab\n"
        "env = rbsl_lab.envs.make('push')\n"
        "env.reset(seed=0)\n"
        "env.step(np.zeros(4, dtype=np.float32))\n"
        "env.close()\n"
    )
    proc = run_python(code)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert proc.stdout == ""


def test_the_command_line_loads_no_viewer_until_a_viz_command_runs() -> None:
    """``rbsl-lab --help`` and every other command stay clear of meshcat, plotly and rbsl_lab.viz."""
    code = (
        "import sys, json\n"
        "from rbsl_lab.cli import build_parser\n"
        "build_parser().format_help()\n"
        "print(json.dumps(sorted(m for m in ('meshcat', 'plotly', 'kaleido', 'rbsl_lab.viz') if m in sys.modules)))\n"
    )
    proc = run_python(code)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == []
