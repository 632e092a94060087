"""plotly figures: their data equal the metrics of hand-made run directories and the agent's numbers."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.cli import main
from rbsl_lab.viz import figures
from rbsl_lab.viz.episodes import Episode

EVAL_KEYS = ("eval/success", "eval/discounted_return", "eval/cost_return", "eval/recovery_frac")


def make_run(root: Path, algo: str, seed: int, curve: list[tuple[float, float, float]], mix: str = "0.5-0.5") -> Path:
    """A run directory by hand: config, metrics (periodic evals then final) and summary."""
    cfg = resolve_config(algo, "push", mix, seed, "smoke")
    d = root / f"{algo}_{mix}_{seed}"
    d.mkdir(parents=True)
    (d / "config.json").write_text(json.dumps(cfg.to_dict()))
    lines = [{"kind": "train", "cycle": 1, "updates": 10, "loss/actor": 1.0}]
    per_cycle = cfg.updates_per_cycle
    for i, (success, ret, cost) in enumerate(curve):
        cycle = (i + 1) * cfg.eval_every if i < len(curve) - 1 else cfg.cycles
        m = {"eval/success": success, "eval/discounted_return": ret, "eval/cost_return": cost}
        m["eval/recovery_frac"] = 0.0
        kind = "eval" if i < len(curve) - 1 else "final"
        lines.append({"kind": kind, "cycle": cycle, "updates": cycle * per_cycle, **m})
    (d / "metrics.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    final = {k: v for k, v in lines[-1].items() if k.startswith("eval/")}
    summary = {"algo": algo, "task": "push", "mix": mix, "seed": seed, "preset": "smoke", "variant": "paper"}
    summary.update(final=final, best={"cycle": lines[1]["cycle"], "metrics": final})
    (d / "summary.json").write_text(json.dumps(summary))
    return d


@pytest.fixture()
def runs(tmp_path: Path) -> Path:
    root = tmp_path / "runs"
    make_run(root, "rbsl", 0, [(0.1, 2.0, 5.0), (0.5, 4.0, 1.0)])
    make_run(root, "rbsl", 1, [(0.3, 3.0, 3.0), (0.7, 6.0, 2.0)])
    make_run(root, "wgcsl", 0, [(0.2, 1.0, 8.0), (0.4, 2.0, 6.0)])
    return root


def test_learning_curves_are_the_runs_metrics(runs: Path) -> None:
    dirs = sorted(p for p in runs.iterdir())
    stats = {s.label: s for s in figures.curve_stats(dirs)}
    cfg = resolve_config("rbsl", "push", "0.5-0.5", 0, "smoke")
    rbsl = stats["rbsl"]
    assert rbsl.seeds == (0, 1)
    per_cycle = cfg.updates_per_cycle
    np.testing.assert_array_equal(rbsl.updates, [cfg.eval_every * per_cycle, cfg.cycles * per_cycle])
    np.testing.assert_allclose(rbsl.mean["eval/discounted_return"], [2.5, 5.0])
    np.testing.assert_allclose(rbsl.std["eval/discounted_return"], [0.5, 1.0])
    np.testing.assert_allclose(rbsl.mean["eval/cost_return"], [4.0, 1.5])
    np.testing.assert_allclose(stats["wgcsl"].std["eval/cost_return"], [0.0, 0.0])
    fig = figures.learning_curves(list(stats.values()))
    lines = {(t.name, t.xaxis): t for t in fig.data if t.mode == "lines+markers"}
    np.testing.assert_allclose(lines[("rbsl (2 seeds)", "x2")].y, [4.0, 1.5])  # cost return panel
    np.testing.assert_allclose(lines[("wgcsl (1 seed)", "x")].y, [1.0, 2.0])
    band = next(t for t in fig.data if t.name == "rbsl band" and t.xaxis == "x")
    np.testing.assert_allclose(band.y, [3.0, 6.0, 4.0, 2.0])  # mean + std, then mean - std reversed
    (limit,) = [s for s in fig.layout.shapes if s.line.dash == "dot"]
    assert limit.y0 == limit.y1 == cfg.cost_limit


def test_tradeoff_plot_and_plot_command(runs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rbsl_lab.results import aggregate, collect, paper_table

    fig = figures.tradeoff(aggregate(collect(runs)))
    ours = {t.name: t for t in fig.data if t.marker.symbol is None}
    assert ours["RbSL: our runs (filled)"].x == (1.5,) and ours["RbSL: our runs (filled)"].y == (0.6,)
    assert ours["RbSL: our runs (filled)"].error_y.array == pytest.approx((0.1,))
    assert ours["WGCSL: our runs (filled)"].x == (6.0,) and ours["WGCSL: our runs (filled)"].y == (0.4,)
    ref = paper_table()[("push", "0.5-0.5", "rbsl")]
    opened = {t.name: t for t in fig.data if t.marker.symbol == "circle-open"}
    assert opened["RbSL: the paper's Table I (open)"].x == (ref.cost,)
    # the legend names what open and filled mean, and each algorithm's colour is on both of its entries
    assert (
        "filled: our runs" in fig.layout.legend.title.text
        and "open: the paper's Table I" in fig.layout.legend.title.text
    )
    for algo in ("RbSL", "WGCSL"):
        assert (
            opened[f"{algo}: the paper's Table I (open)"].marker.color
            == ours[f"{algo}: our runs (filled)"].marker.color
        )
    assert ours["RbSL: our runs (filled)"].marker.color != ours["WGCSL: our runs (filled)"].marker.color

    out = tmp_path / "figs"
    assert main(["plot", str(runs), "--out", str(out), "--no-png"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["curves_push_0.5-0.5.html", "plotly.min.js", "tradeoff.html"]
    html = (out / "tradeoff.html").read_text()
    assert 'src="plotly.min.js"' in html and "cdn.plot.ly" not in html  # offline, shared script
    capsys.readouterr()
    assert main(["plot", str(tmp_path / "none"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such directory" in err


def test_html_is_the_same_bytes_each_time(tmp_path: Path) -> None:
    stats = figures.curve_stats([make_run(tmp_path, "gcsl", 0, [(0.1, 1.0, 2.0), (0.2, 2.0, 1.0)])])
    fig = figures.learning_curves(stats)
    first = figures.write_figure(fig, tmp_path / "a" / "c.html", plotlyjs="directory", png=False)
    second = figures.write_figure(fig, tmp_path / "b" / "c.html", plotlyjs="directory", png=False)
    html = first[0].read_text()
    assert 'id="rbsl-c"' in html and html == second[0].read_text()


@pytest.mark.skipif(not figures.png_available(), reason="PNG export needs kaleido and a Chromium")
def test_png_export(tmp_path: Path) -> None:
    from PIL import Image

    stats = figures.curve_stats([make_run(tmp_path, "gcsl", 0, [(0.1, 1.0, 2.0), (0.2, 2.0, 1.0)])])
    written = figures.write_figure(figures.learning_curves(stats), tmp_path / "c.html")
    assert [p.name for p in written] == ["c.html", "c.png"]
    assert Image.open(written[1]).size == (1000, 420)


def _agent(algo: str, task: str, one_thread: Any = None) -> tuple[Any, Any]:
    from rbsl_lab.train import build, load_training_data

    cfg = resolve_config(algo, task, "0.5-0.5", 0, "smoke")
    ds = load_training_data(cfg)
    run = build(cfg, ds)
    recovery = run.recovery_sampler
    for _ in range(3):
        run.agent.train_cycle(
            lambda: run.goal_sampler.sample(run.rng, 64),
            (lambda: recovery.sample(run.rng, 64)) if recovery is not None else None,
        )
    return run, ds


def test_weight_factors_compose_the_wgcsl_weight(one_torch_thread: None) -> None:
    from rbsl_lab.algos.weights import wgcsl_weights

    run, _ = _agent("wgcsl", "push")
    batch = run.goal_sampler.sample(np.random.default_rng(5), 256)
    f = figures.weight_factors(run.agent, batch)
    cfg = run.agent.cfg
    threshold = run.agent.goal.queue.threshold()
    adv = torch.from_numpy(f["A"]).float()
    expected = wgcsl_weights(adv, batch.offset, cfg.gamma, threshold, cfg.adv_clip, cfg.eps)
    np.testing.assert_allclose(f["w"], expected.double().numpy(), rtol=1e-5)
    assert set(np.unique(f["eps(A)"])) <= {1.0, cfg.eps}
    np.testing.assert_allclose(f["gamma^(t'-t)"], cfg.gamma ** batch.offset.double().numpy())
    fig = figures.weight_histograms(f)
    assert [t.x.tolist() for t in fig.data] == [f[k].tolist() for k in ("gamma^(t'-t)", "clip(exp(A))", "eps(A)", "w")]


def test_q_c_map_sweeps_the_tested_point_around_the_obstacle(one_torch_thread: None) -> None:
    from rbsl_lab.envs import get_task

    run, ds = _agent("rbsl", "push")
    agent = run.agent
    obs, goal = ds.o[0, 0], ds.g[0, 0]
    grid = figures.q_c_grid(agent, "push", obs, goal, "xy", extent=0.2, n=9)
    spec = get_task("push")
    assert grid.limit == agent.recovery.limit
    np.testing.assert_allclose(grid.u[[0, -1]], obs[spec.obstacle_slice][0] + np.array([-0.2, 0.2]), atol=1e-6)
    # one grid value, computed directly: block and gripper moved together, relative features kept
    j, i = 2, 7
    delta = np.array([grid.u[i] - obs[3], grid.v[j] - obs[4], 0.0])
    moved = figures.shift_tested_point("push", obs, delta[None])[0]
    np.testing.assert_allclose(moved[3:6], [grid.u[i], grid.v[j], obs[5]], atol=1e-6)
    np.testing.assert_allclose(moved[6:9], obs[6:9])  # object - gripper unchanged
    base = spec.obstacle_obs_index
    np.testing.assert_allclose(moved[base + 9 : base + 12], obs[spec.obstacle_slice] - moved[3:6], atol=1e-6)
    with torch.no_grad():
        o, g = torch.from_numpy(moved[None]), torch.from_numpy(goal[None])
        direct = float(agent.recovery.q_c(o, g, agent.goal.actor(o, g))[0])
    assert grid.q_c[j, i] == pytest.approx(direct, abs=1e-6)
    fig = figures.q_c_map(grid, "push")
    contour = next(t for t in fig.data if t.type == "contour")
    assert contour.contours.start == contour.contours.end == agent.recovery.limit
    box, obstacle = fig.layout.shapes
    half = 0.09 + 0.025 + 0.05  # the paper's cost box on x
    assert (box.x0, box.x1) == pytest.approx((obs[25] - half, obs[25] + half))
    assert (obstacle.x0, obstacle.x1) == pytest.approx((obs[25] - 0.09, obs[25] + 0.09))


def test_switching_timeline_shows_the_stored_steps() -> None:
    n = 50
    rng = np.random.default_rng(0)
    q_c = rng.uniform(0, 2, n)
    rec = q_c > 0.95
    cost = np.zeros(n)
    cost[[7, 8]] = 1
    ep = Episode("push", np.zeros((n + 1, 22)), np.zeros((n + 1, 3)), np.zeros(3), np.zeros(3), cost, rec, q_c,
                 False, "test episode", 0)  # fmt: skip
    fig = figures.switching_timeline(ep, 0.95)
    by_name = {t.name: t for t in fig.data}
    np.testing.assert_array_equal(by_name["Q_C(s, pi_g(s, g), g)"].y, q_c)
    np.testing.assert_array_equal(by_name["pi_r acted"].x, np.flatnonzero(rec))
    np.testing.assert_array_equal(by_name["pi_g acted"].x, np.flatnonzero(~rec))
    np.testing.assert_array_equal(by_name["step cost (c_t = 1)"].x, [7, 8])
    (limit,) = fig.layout.shapes
    assert limit.y0 == 0.95


def _rendered(html: Path) -> str:
    """The page's DOM after headless Chromium ran it (no network)."""
    import shutil
    import subprocess

    chromium = shutil.which("chromium") or shutil.which("chromium-headless-shell")
    if chromium is None:
        pytest.skip("no chromium")
    cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--proxy-server=127.0.0.1:9",
           "--virtual-time-budget=3000", "--dump-dom", html.as_uri()]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=True).stdout


def test_standalone_figures_work_copied_alone_and_follow_the_window(runs: Path, tmp_path: Path) -> None:
    """Issue 24: a figure copied alone was a blank page (it loads plotly.min.js from its folder)."""
    shared, alone = tmp_path / "shared", tmp_path / "alone"
    assert main(["plot", str(runs), "--out", str(shared), "--no-png"]) == 0
    assert main(["plot", str(runs), "--out", str(alone), "--no-png", "--standalone"]) == 0
    assert sorted(p.name for p in alone.iterdir()) == ["curves_push_0.5-0.5.html", "tradeoff.html"]
    for folder in (shared, alone):
        copied = tmp_path / f"mail_{folder.name}"
        copied.mkdir()
        shutil_copy = __import__("shutil").copy2
        shutil_copy(folder / "tradeoff.html", copied / "tradeoff.html")
        dom = _rendered(copied / "tradeoff.html")
        drawn = "main-svg" in dom  # plotly drew its SVG
        assert drawn == (folder is alone), folder
    html = (alone / "tradeoff.html").read_text()
    assert '<script charset="utf-8" src="plotly.min.js"></script>' not in html and "<script src=" not in html
    assert '"responsive": true' in html and "height:92vh; width:100%;" in html
    assert '"height":450' not in html and '"width":600' not in html  # the PNG's fixed size stays out of the page
