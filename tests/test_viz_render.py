"""Stored episodes as animations and files: frames per step, dataset replay, offline HTML, the CLI."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path

import mujoco
import numpy as np
import pytest
import umsgpack

from rbsl_lab.cli import main
from rbsl_lab.data.catalog import shipped_datasets_dir
from rbsl_lab.viz.animation import COST_COLOUR, DATA_COLOUR, GOAL_COLOUR, RECOVERY_COLOUR, animate, step_colours
from rbsl_lab.viz.commands import animation_command, frame_times, pack
from rbsl_lab.viz.episodes import EpisodeError, dataset_episodes, run_episodes, task_dt, task_model
from rbsl_lab.viz.export import page


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A real (tiny) RbSL run: smoke preset on ReachObstacle, a few seconds."""
    import torch

    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.train import train

    n = torch.get_num_threads()
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("viz") / "run"
    train(resolve_config("rbsl", "reach", "0.1-0.9", 0, "smoke"), out)
    torch.set_num_threads(n)
    yield out


def test_run_episodes_are_the_stored_ones(run_dir: Path) -> None:
    stored = np.load(run_dir / "evals" / "final.npz")
    eps = run_episodes(run_dir, "final", [0, 3])
    assert [e.index for e in eps] == [0, 3]
    for e in eps:
        np.testing.assert_array_equal(e.qpos, stored["qpos"][e.index])
        np.testing.assert_array_equal(e.goal, stored["goal"][e.index])
        np.testing.assert_array_equal(e.recovery, stored["recovery"][e.index])
        assert e.steps == 50 and e.qpos.shape[0] == 51
        assert "rbsl reach 0.1-0.9 seed 0, final evaluation, episode" in e.label
    summary = json.loads((run_dir / "summary.json").read_text())
    best = run_episodes(run_dir, "best", [0])[0]
    archive = np.load(run_dir / "evals" / f"cycle_{summary['best']['cycle']:06d}.npz")
    np.testing.assert_array_equal(best.qpos, archive["qpos"][0])
    with pytest.raises(EpisodeError, match=r"episode 4 is out of range: evals/final\.npz holds 4"):
        run_episodes(run_dir, "final", [4])


def test_animation_has_one_frame_per_stored_step(run_dir: Path) -> None:
    eps = run_episodes(run_dir, "final", [1, 2])
    anim = animate(eps)
    assert anim.dt == pytest.approx(task_dt("reach")) == pytest.approx(0.04)
    assert [p.shape[0] for p in anim.poses] == [51, 51]
    cmd = umsgpack.unpackb(pack([animation_command(anim)])[0])
    assert cmd["animations"], "the arm does not move"
    times = frame_times(anim)
    for clip in cmd["animations"]:
        assert clip["clip"]["fps"] == pytest.approx(25.0)
        for track in clip["clip"]["tracks"]:
            if track["name"] == ".position":
                # episode k: its 51 states one frame apart, then one key holding the last state
                assert track["times"] == times[0] + times[1]
                assert np.diff(track["times"][:51]).tolist() == [1.0] * 50
                assert len(track["values"]) == 3 * (2 * 52)
    # every clip spans the whole sequence (meshcat loops each clip on its own)
    end = times[1][-1]
    for clip in cmd["animations"]:
        assert clip["clip"]["duration"] == pytest.approx(end / 25.0)
        for track in clip["clip"]["tracks"]:
            assert track["times"][0] == 0.0 and track["times"][-1] == end, clip["path"]
    # the paths grow: segment t of episode k shows from s_{t+1} until episode k ends
    vis = {c["path"]: c["clip"]["tracks"][0] for c in cmd["animations"] if c["path"].startswith("/rbsl/paths/")}
    start = anim.start_frame(1)
    assert start == 51 + anim.hold_frames
    assert vis["/rbsl/paths/0/4"]["times"] == [0.0, 5.0, float(start), end]
    assert vis["/rbsl/paths/0/4"]["values"] == [False, True, False, False]
    assert vis["/rbsl/paths/1/0"]["times"] == [0.0, float(start + 1), end]
    assert vis["/rbsl/paths/1/0"]["values"] == [False, True, True]

    def shown(path: str, frame: float) -> bool:  # a boolean track holds each key's value until the next
        track = vis[path]
        return bool(track["values"][max(i for i, t in enumerate(track["times"]) if t <= frame)])

    for frame, k_playing, grown in ((3.0, 0, 3), (50.5, 0, 50), (start + 10.5, 1, 10), (end, 1, 50)):
        for k in (0, 1):
            on = [t for t in range(50) if f"/rbsl/paths/{k}/{t}" in vis and shown(f"/rbsl/paths/{k}/{t}", frame)]
            want = [t for t in range(grown) if f"/rbsl/paths/{k}/{t}" in vis] if k == k_playing else []
            assert on == want, (frame, k)
    # the marker follows the tested point
    marker = next(c for c in cmd["animations"] if c["path"] == "/rbsl/paths/marker")["clip"]["tracks"][0]
    np.testing.assert_allclose(marker["values"][3 * 10 : 3 * 10 + 3], eps[0].point[10], atol=1e-6)
    # the goal marker jumps to the second episode's goal when it starts
    goal = next(c for c in cmd["animations"] if c["path"] == "/rbsl/sites/target0")["clip"]["tracks"][0]
    np.testing.assert_allclose(goal["values"][:3], eps[0].goal, atol=1e-6)
    np.testing.assert_allclose(goal["values"][3 * 52 : 3 * 52 + 3], eps[1].goal, atol=1e-6)


def test_step_colours_follow_policy_and_cost(run_dir: Path) -> None:
    e = run_episodes(run_dir, "final", [0])[0]
    cost = np.zeros(50)
    cost[[3, 4]] = 1
    rec = np.zeros(50, bool)
    rec[[4, 5]] = True
    from dataclasses import replace

    colours = step_colours(replace(e, cost=cost, recovery=rec))
    assert colours.shape == (50, 3)
    np.testing.assert_array_equal(colours[[3, 4]], [COST_COLOUR] * 2)  # red wins
    np.testing.assert_array_equal(colours[5], RECOVERY_COLOUR)
    np.testing.assert_array_equal(colours[[0, 6, 49]], [GOAL_COLOUR] * 3)
    np.testing.assert_array_equal(step_colours(replace(e, cost=cost, recovery=None))[0], GOAL_COLOUR)  # no switching
    np.testing.assert_array_equal(step_colours(replace(e, recovery=None, from_dataset=True))[0], DATA_COLOUR)


def test_dataset_episodes_replay_to_the_stored_positions() -> None:
    path = shipped_datasets_dir() / "push_expert.npz"
    from rbsl_lab.data import load

    ds = load(path)
    (ep,) = dataset_episodes(path, [2])
    model = task_model("push")
    data = mujoco.MjData(model)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object0")
    for t in (0, 25, 50):  # the replayed qpos puts the block where the dataset says it was
        data.qpos[:] = ep.qpos[t]
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.xpos[body], ds.ag[2, t], atol=1e-5)
    np.testing.assert_array_equal(ep.cost, ds.c[2])
    assert ep.recovery is None and ep.from_dataset and "push_expert.npz, episode 2 (expert)" in ep.label


def test_a_dataset_that_does_not_replay_is_refused(tmp_path: Path) -> None:
    from dataclasses import replace

    from rbsl_lab.data import load, save

    ds = load(shipped_datasets_dir() / "reach_expert.npz").select(np.arange(2))
    u = ds.u.copy()
    u[1, 10:] = -u[1, 10:]  # other actions, same stored positions: the replay leaves them
    save(replace(ds, u=u), tmp_path / "bent.npz")
    assert len(dataset_episodes(tmp_path / "bent.npz", [0])) == 1
    with pytest.raises(EpisodeError, match=r"episode 1 does not replay: at step 11"):
        dataset_episodes(tmp_path / "bent.npz", [1])


class _Refs(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.refs: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self.refs += [f"{tag} {k}={v}" for k, v in attrs if k in ("src", "href", "srcset", "data", "action")]


def test_html_is_standalone_and_references_no_network(run_dir: Path) -> None:
    html = page(animate(run_episodes(run_dir, "final", [0])))
    parser = _Refs()
    parser.feed(html)
    assert parser.refs == [], "the page loads something from outside"
    assert "link" not in parser.tags and "iframe" not in parser.tags
    assert parser.tags.count("script") == 2  # the viewer and the commands, both inline
    # nothing in the page fetches, opens a socket or imports from an address
    scripts = html[html.index("<script>") :]
    assert not re.search(r"""(fetch|import|open)\(\s*["'](https?:|wss?:|//)""", scripts)
    assert not re.search(r"url\(\s*['\"]?(https?:|//)", html)
    assert "viewer.connect(" not in html
    assert len(html) > 1_000_000  # viewer and meshes are in it


def _cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        code = main(args)
    except SystemExit as exc:  # argparse errors
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    return code, err


def test_render_cli_writes_html_and_refuses_bad_input(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ep.html"
    assert _cli(["render", str(run_dir), "--episodes", "0,3", "--out", str(out)], capsys)[0] == 0
    first = out.read_bytes()
    assert b"episode 3" in first
    bad = [
        (["render", str(run_dir), "--episodes", "7", "--out", str(tmp_path / "a.html")], "episode 7 is out of range"),
        (["render", str(tmp_path / "nope"), "--out", str(tmp_path / "a.html")], "no such run directory"),
        (["render", str(run_dir), "--out", str(tmp_path / "a.mp4")], "unknown output format '.mp4'"),
        (["render", str(run_dir), "--out", str(out)], "already exists (use --force"),
        (["render", str(run_dir), "--episodes", "x", "--out", str(tmp_path / "a.html")], "expected episode numbers"),
        (["render", "--out", str(tmp_path / "a.html")], "needs a RUN_DIR or --dataset"),
        (["render", "--dataset", str(tmp_path / "no.npz"), "--out", str(tmp_path / "a.html")], "no such file"),
        (
            [
                "render",
                "--dataset",
                str(shipped_datasets_dir() / "slide_random.npz"),
                "--episodes",
                "99999",
                "--out",
                str(tmp_path / "a.html"),
            ],
            "episode 99999 is out of range",
        ),
    ]
    for args, message in bad:
        code, err = _cli(args, capsys)
        assert code == 2, args
        assert err.count("\n") == 1 and "error: " in err and message in err, err
    assert out.read_bytes() == first  # nothing overwritten
    assert not (tmp_path / "a.html").exists()
    assert _cli(["render", str(run_dir), "--which", "best", "--out", str(out), "--force"], capsys)[0] == 0


def test_render_cli_png_strip_of_a_dataset_episode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    out = tmp_path / "strip.png"
    path = shipped_datasets_dir() / "pickandplace_expert.npz"
    assert _cli(["render", "--dataset", str(path), "--episodes", "1", "--out", str(out)], capsys)[0] == 0
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (320, 6 * 320, 3)
    shots = img.reshape(320, 6, 320, 3).transpose(1, 0, 2, 3)
    assert np.abs(shots[0].astype(int) - shots[-1].astype(int)).max() > 100  # the arm moved


def test_render_command_runs_as_a_process(run_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "x.gif"
    proc = subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", "render", str(run_dir), "--out", str(tmp_path / "x.svg")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [
        f"rbsl-lab: error: {tmp_path / 'x.svg'}: unknown output format '.svg'; valid: .html, .gif, .png"
    ]
    assert not out.exists()
    # a render of stored episodes needs no networks: torch stays unloaded (a quick start)
    code = (
        "import sys; from rbsl_lab.cli import main; "
        f"c = main(['render', {str(run_dir)!r}, '--out', {str(tmp_path / 'y.html')!r}]); "
        "print(c, 'torch' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert proc.stdout.strip().splitlines()[-1] == "0 False", proc.stderr
    assert (tmp_path / "y.html").stat().st_size > 1_000_000


def test_gif_has_one_frame_per_step_at_the_env_dt(run_dir: Path) -> None:
    from io import BytesIO

    from PIL import GifImagePlugin, Image

    from rbsl_lab.viz.frames import gif_bytes

    eps = run_episodes(run_dir, "final", [0])
    img = Image.open(BytesIO(gif_bytes(eps, size=96)))
    assert isinstance(img, GifImagePlugin.GifImageFile)
    assert img.n_frames == 51
    durations = []
    for i in range(img.n_frames):
        img.seek(i)
        durations.append(img.info["duration"])
    assert durations == [40] * 50 + [600]  # one frame per step at dt, the episode's end held


@pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated:DeprecationWarning")
def test_live_server_binds_localhost_and_ends_by_pid(run_dir: Path) -> None:
    import urllib.request

    from rbsl_lab.viz.camera import FETCH_CAMERA
    from rbsl_lab.viz.commands import animation_commands
    from rbsl_lab.viz.live import serve

    viewer = serve(animation_commands(animate(run_episodes(run_dir, "final", [0])), FETCH_CAMERA))
    try:
        assert viewer.url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(viewer.url, timeout=10) as response:
            assert response.status == 200 and b"MeshCat" in response.read()
    finally:
        viewer.close()
    assert viewer.process.returncode is not None


def test_notebook_view_is_the_page_in_an_iframe_srcdoc(run_dir: Path) -> None:
    import html as html_lib

    from rbsl_lab.viz.export import show

    eps = run_episodes(run_dir, "final", [2])
    cell = show(eps, height=300)._repr_html_()
    assert cell.startswith('<iframe srcdoc="') and "height: 300px" in cell
    doc = cell[len('<iframe srcdoc="') : cell.index('" style=')]
    assert '"' not in doc  # attribute-safe
    assert html_lib.unescape(doc) == page(animate(eps))  # the standalone page, no server URL


def _pixel(camera: object, point: np.ndarray, w: int = 800, h: int = 600) -> tuple[float, float]:
    from rbsl_lab.viz.camera import Camera

    assert isinstance(camera, Camera)
    eye, target = camera.position, np.asarray(camera.lookat)
    f = (target - eye) / np.linalg.norm(target - eye)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(point) - eye
    tan = np.tan(np.radians(camera.fovy) / 2)
    x, y = (d @ r) / ((d @ f) * tan * w / h), (d @ u) / ((d @ f) * tan)
    return (x + 1) / 2 * w, (1 - y) / 2 * h


@pytest.mark.parametrize("task", ["reach", "push", "pickandplace", "slide"])
def test_the_default_view_frames_the_table_and_looks_across_start_to_goal(task: str) -> None:
    """Issue 24: the old camera showed the work area in a quarter of the frame and often hid the goal."""
    from rbsl_lab.viz.animation import episodes_camera
    from rbsl_lab.viz.camera import TABLE_TOP
    from rbsl_lab.viz.export import PAGE_ASPECT

    eps = dataset_episodes(shipped_datasets_dir() / f"{task}_expert.npz", [0, 1, 2])
    for e in eps:
        cam = episodes_camera([e], aspect=PAGE_ASPECT)
        cx, cy, hx, hy, z = TABLE_TOP
        corners = [_pixel(cam, np.array([cx + a * hx, cy + b * hy, z])) for a in (-1, 1) for b in (-1, 1)]
        xs, ys = [p[0] for p in corners], [p[1] for p in corners]
        assert min(xs) >= 0 and max(xs) <= 800 and min(ys) >= 0 and max(ys) <= 600  # the whole table top
        assert (max(xs) - min(xs)) * (max(ys) - min(ys)) > 0.15 * 800 * 600  # big: the old view gave it 5%
        for p in (e.goal, e.obstacle, *e.point):
            px, py = _pixel(cam, p)
            assert 0 <= px <= 800 and 0 <= py <= 600
        start, goal = _pixel(cam, e.point[0]), _pixel(cam, e.goal)
        if np.linalg.norm(e.goal[:2] - e.point[0][:2]) > 0.1:  # across the line: start and goal apart sideways
            assert abs(goal[0] - start[0]) > 0.8 * abs(goal[1] - start[1])


def test_gif_captions_are_one_line_and_readable_below_full_size(run_dir: Path) -> None:
    """Issue 24: ~9-pixel captions wrapped over lines were unreadable once a GIF was scaled down."""
    from rbsl_lab.viz.frames import _labelled, _step_text

    (ep,) = run_episodes(run_dir, "final", [0])
    text = _step_text(ep, 3)
    assert "\n" not in text and "step 3/50" in text and ("pi_r acts" in text or "pi_g acts" in text)
    img = np.asarray(_labelled(np.zeros((480, 480, 3), np.uint8), text))
    band = np.flatnonzero(img[:, 0, 0] == 255)  # the rows of the white caption band (its left margin)
    assert 20 <= len(band) <= 40 and band[-1] == 479  # one line of ~19-pixel text at the bottom
    ink = np.flatnonzero((img[band[0] :, :, 0] < 128).any(axis=1))
    assert ink[-1] - ink[0] >= 12  # letters at least 12 pixels tall (half size: 6, as the old full size was 9)
