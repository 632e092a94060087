"""An exported page in headless Chromium (Debian's package; ``.ci/run`` installs it when missing).

The page is opened from disk with every network request sent to a dead proxy, at two moments
(``#t=``). The screenshot must show the scene where the camera puts it: the obstacle's amber at
the obstacle's projected centre, the goal's red at the goal's, and the later screenshot must
differ from the first around the gripper's projected positions (the arm moved there).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from rbsl_lab.data.catalog import shipped_datasets_dir
from rbsl_lab.viz.animation import animate
from rbsl_lab.viz.camera import FETCH_CAMERA
from rbsl_lab.viz.episodes import dataset_episodes
from rbsl_lab.viz.export import page

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-headless-shell")
W, H = 800, 600

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium (.ci/run installs Debian's package)")


def screenshot(html: Path, seconds: float, out: Path) -> np.ndarray:
    from PIL import Image

    assert CHROMIUM is not None
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--use-gl=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--proxy-server=127.0.0.1:9",  # any network request would fail
        "--hide-scrollbars",
        f"--window-size={W},{H}",
        "--virtual-time-budget=2000",
        f"--screenshot={out}",
        f"{html.as_uri()}#t={seconds}",
    ]
    subprocess.run(cmd, capture_output=True, timeout=120, check=True)
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def project(point: np.ndarray) -> tuple[int, int]:
    """Pixel of a world point in the page's view (a perspective camera at FETCH_CAMERA, z up)."""
    eye, target = FETCH_CAMERA.position, np.asarray(FETCH_CAMERA.lookat)
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(point) - eye
    tan = np.tan(np.radians(FETCH_CAMERA.fovy) / 2)
    x, y = (d @ r) / ((d @ f) * tan * W / H), (d @ u) / ((d @ f) * tan)
    return round((x + 1) / 2 * W), round((1 - y) / 2 * H)


def near(img: np.ndarray, px: tuple[int, int], radius: int = 6) -> np.ndarray:
    x, y = px
    return img[max(y - radius, 0) : y + radius + 1, max(x - radius, 0) : x + radius + 1].reshape(-1, 3)


def amber(p: np.ndarray) -> np.ndarray:
    mask: np.ndarray = (p[:, 0] > 150) & (p[:, 0] - p[:, 2] > 90) & (p[:, 1] > p[:, 2] + 30) & (p[:, 0] > p[:, 1])
    return mask


def red(p: np.ndarray) -> np.ndarray:
    return (p[:, 0] > 120) & (p[:, 1] < 70) & (p[:, 2] < 70)


def test_exported_page_shows_the_scene_and_the_arm_moves(tmp_path: Path) -> None:
    (ep,) = dataset_episodes(shipped_datasets_dir() / "reach_expert.npz", [0])
    html = tmp_path / "reach.html"
    html.write_text(page(animate([ep])))
    first = screenshot(html, 0.0, tmp_path / "t0.png")
    later = screenshot(html, 1.6, tmp_path / "t1.png")  # step 40
    assert first.shape == (H, W, 3)
    for img in (first, later):
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200, "a blank canvas"
        assert amber(near(img, project(ep.obstacle))).sum() > 20, "no obstacle amber at the obstacle"
    assert red(near(first, project(ep.goal), 4)).sum() > 5, "no goal red at the goal"
    # somewhere the image is all amber / all red: the colours really are the scene's
    assert amber(first.reshape(-1, 3)).sum() > 400 and red(first.reshape(-1, 3)).sum() > 20
    changed = np.abs(first - later).sum(-1) > 60
    assert 0.002 < changed.mean() < 0.3, f"{changed.mean():.4f} of the pixels changed"
    for t in (0, 40):  # the gripper (Reach's tested point) left and reached these places
        assert near(changed[..., None].repeat(3, -1), project(ep.point[t]), 8)[:, 0].sum() > 10, t
