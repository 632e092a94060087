"""The notebooks' helpers and widget callbacks, on the shipped data and agent."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.data.mixtures import mix
from rbsl_lab.data.recovery import discounted_sum
from rbsl_lab.teaching import assets, fast_mode, pick, shipped_agent_dir, task_data
from rbsl_lab.teaching.cost_views import q_c_along_episode, q_c_forms_figure, q_c_map_view
from rbsl_lab.teaching.data_views import (
    dataset_stats,
    first_costly_success,
    format_rows,
    mixture_filter_table,
    path_figure,
    shaping_figure,
    task_table,
)
from rbsl_lab.teaching.relabel_views import relabel_demo, relabel_figure, unsafe_endings
from rbsl_lab.teaching.switch_views import recovery_share, reswitch, switching_view


def test_fast_mode_and_pick(monkeypatch: pytest.MonkeyPatch) -> None:
    for value, expected in (("1", True), ("yes", True), ("0", False), ("", False), ("false", False)):
        monkeypatch.setenv("RBSL_LAB_FAST", value)
        assert fast_mode() is expected
        assert pick(10, 2) == (2 if expected else 10)
    monkeypatch.delenv("RBSL_LAB_FAST")
    assert not fast_mode()


def test_tables() -> None:
    rows = task_table()
    assert [r["task"] for r in rows] == ["reach", "push", "pickandplace", "slide"]
    assert rows[0]["cost box half-widths x y z (m)"] == "0.090 0.090 0.110"
    assert rows[1]["cost box half-widths x y z (m)"].endswith("-")  # Push tests x, y only
    text = format_rows([{"a": 1, "b": 0.5}, {"a": 22, "b": 1.25}])
    assert text.splitlines() == ["a   b    ", "1   0.500", "22  1.250"]


def test_dataset_stats_and_filters_match_the_arrays() -> None:
    expert, random = task_data("reach")
    stats = dataset_stats(expert)
    assert stats["episodes"] == expert.r.shape[0]
    assert stats["success"] == pytest.approx(float(np.mean(expert.r[:, -1] > 0)))
    rows = {r["mixture"]: r for r in mixture_filter_table(expert, random, ("1-0", "0.1-0.9"))}
    ds = mix(expert, random, "0.1-0.9")
    keep = (discounted_sum(ds.r) > 0) & (discounted_sum(ds.c) > 0)
    assert rows["0.1-0.9"]["|D_rec| paper (R > 0, C > 0)"] == int(keep.sum())
    assert rows["0.1-0.9"]["cost steps in D_rec"] == int(ds.c[keep].sum())
    assert rows["0.1-0.9"]["|D_rec| release"] == ds.r.shape[0]  # the release keeps all of Reach
    assert rows["1-0"]["expert"] == expert.r.shape[0]
    i = first_costly_success(expert)
    assert expert.r[i].sum() > 0 and expert.c[i].sum() > 0
    assert not np.any((expert.r[:i].sum(1) > 0) & (expert.c[:i].sum(1) > 0))


def test_shaping_figure_marks_the_zeroed_steps() -> None:
    fig = shaping_figure(np.array([0, 1, 1, 0, 1, 0, 1], dtype=np.float32))
    assert list(fig.data[1].y) == [0, 1, 0, 0, 0, 0, 1]
    assert list(fig.data[2].x) == [2, 4]


def test_path_figure_colours_cost_steps() -> None:
    expert, _ = task_data("reach")
    i = first_costly_success(expert)
    fig = path_figure(expert, i)
    colours = list(fig.data[0].marker.color)
    assert colours.count("#d62728") == int(expert.c[i].sum())
    assert len(fig.data[0].x) == expert.ag.shape[1]


def test_relabel_demo_rule_and_indices() -> None:
    _, random = task_data("reach")
    ends = unsafe_endings(random)
    assert np.array_equal(ends, random.c[:, -1] > 0)
    bad = int(np.flatnonzero(ends)[0])
    kept = relabel_demo(random, bad, 5, prob=1.0, unsafe_rule=True)
    assert kept.unsafe_end and not kept.relabelled.any()
    assert np.allclose(kept.goals, random.g[bad, 5])
    free = relabel_demo(random, bad, 5, prob=1.0, unsafe_rule=False)
    assert free.relabelled.all()
    assert np.all((free.t_future >= 6) & (free.t_future <= random.r.shape[1]))
    assert np.allclose(free.goals, random.ag[bad, free.t_future])
    fig = relabel_figure(random, free)
    assert "relabelled g' (24 of 24 draws)" in [t.name for t in fig.data]
    with pytest.raises(ValueError, match="step 50 out of range"):
        relabel_demo(random, 0, 50)


def test_q_c_along_episode_by_hand() -> None:
    c = np.array([0.0, 1.0, 0.0, 1.0])
    assert np.allclose(q_c_along_episode(c, 0.5, absorbing=True), [0.5, 1.0, 0.5, 1.0])
    assert np.allclose(q_c_along_episode(c, 0.5, absorbing=False), [0.625, 1.25, 0.5, 1.0])
    fig = q_c_forms_figure(c, gamma=0.98, limit=1.5)
    assert fig.data[1].name == f"l' = {constraint_limit(1.5, 0.98, 50, True):.3f}"


@pytest.fixture(scope="module")
def shipped() -> tuple[object, object, list[object]]:
    from rbsl_lab.train import load_agent
    from rbsl_lab.viz.episodes import run_episodes

    cfg, agent, _ = load_agent(shipped_agent_dir())
    return cfg, agent, run_episodes(shipped_agent_dir(), "final", list(range(20)))  # type: ignore[return-value]


def test_shipped_agent_is_small_and_loads(shipped: tuple[object, object, list[object]]) -> None:
    cfg = shipped[0]
    assert cfg.algo == "rbsl" and cfg.task == "reach"  # type: ignore[attr-defined]
    size = sum(p.stat().st_size for p in shipped_agent_dir().rglob("*") if p.is_file())
    assert size < 2_000_000


def test_reswitch_reproduces_the_stored_decisions(shipped: tuple[object, object, list[object]]) -> None:
    cfg, _, episodes = shipped
    for ep in episodes:
        again = reswitch(ep, cfg.q_c_limit)  # type: ignore[attr-defined, arg-type]
        assert again.recovery is not None
        assert np.array_equal(again.recovery, ep.recovery)  # type: ignore[attr-defined]
    assert recovery_share(episodes, np.inf) == 0.0  # type: ignore[arg-type]
    assert recovery_share(episodes, -np.inf) == 1.0  # type: ignore[arg-type]
    low = recovery_share(episodes, 0.05)  # type: ignore[arg-type]
    assert low >= recovery_share(episodes, 0.5)  # type: ignore[arg-type]
    fig = switching_view(episodes, 0, 0.75, 0.98, True)  # type: ignore[arg-type]
    assert f"l' = {constraint_limit(0.75, 0.98, 50, True):.3f}" in fig.layout.title.text


def test_q_c_map_view_uses_the_converted_limit(shipped: tuple[object, object, list[object]]) -> None:
    from rbsl_lab.viz.figures import start_observation

    _, agent, _ = shipped
    obs, goal = start_observation("reach", 0)
    fig = q_c_map_view(agent, obs, goal, "xy", 0.75, n=9)
    assert f"l' = {constraint_limit(0.75, 0.98, 50, True):.3f}" in fig.layout.title.text
    assert np.asarray(fig.data[0].z).shape == (9, 9)


def test_interact_calls_once_and_returns_nothing() -> None:
    code = (
        "from rbsl_lab.teaching.widgets import interact\n"
        "seen = []\n"
        "out = interact(lambda x, flag: seen.append((x, flag)), x=(0, 10), flag=True)\n"
        "print(out, seen)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("None [(5, True)]")


def test_interact_without_widgets_calls_once_with_the_same_values() -> None:
    code = (
        "import os; os.environ['RBSL_LAB_NO_WIDGETS'] = '1'\n"
        "from rbsl_lab.teaching.widgets import interact, fixed\n"
        "seen = []\n"
        "interact(lambda x, flag, name, k: seen.append((x, flag, name, k)), x=(0, 10), flag=True,"
        " name=['a', 'b'], k=fixed(7))\n"
        "print(seen)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[(5, True, 'a', 7)]"


def test_agent_dir_override(monkeypatch: pytest.MonkeyPatch, tmp_path: object) -> None:
    monkeypatch.setenv("RBSL_LAB_AGENT", str(tmp_path))
    assert str(assets.shipped_agent_dir()) == str(tmp_path)


def test_weight_views_on_the_shipped_agent(shipped: tuple[object, object, list[object]]) -> None:
    from rbsl_lab.teaching.weight_views import (
        agent_batch,
        queue_trace,
        toggled_weight,
        top_share,
        weight_toggle_view,
        with_threshold,
    )
    from rbsl_lab.viz.figures import weight_factors

    _, agent, _ = shipped
    batch = agent_batch(agent, 64)
    assert batch.o.shape[0] == 64
    f = weight_factors(agent, batch)  # type: ignore[arg-type]
    g = with_threshold(f, float(np.median(f["A"])))
    assert np.array_equal(g["eps(A)"] == 1.0, f["A"] > np.median(f["A"]))
    assert np.allclose(g["w"], toggled_weight(g, {}))
    assert np.allclose(toggled_weight(g, {"eps(A)": False}), g["gamma^(t'-t)"] * g["clip(exp(A))"])
    assert np.all(toggled_weight(g, dict.fromkeys(("gamma^(t'-t)", "clip(exp(A))", "eps(A)"), False)) == 1.0)
    assert top_share(np.ones(10)) == pytest.approx(0.2)
    assert top_share(np.array([0.0, 0.0, 0.0, 0.0, 1.0])) == 1.0
    fig = weight_toggle_view(g, True, True, False)
    assert fig.layout.title.text.startswith("w = gamma^(t'-t) * clip(exp(A)):")
    pct, thr = queue_trace(np.arange(100.0), 10, 50, baw_delta=5.0, baw_max=30.0)
    assert np.allclose(pct, [5, 10, 15, 20, 25, 30, 30, 30, 30, 30])
    assert np.all(np.diff(pct) >= 0) and thr[-1] > thr[0]


def test_recovery_views_on_the_shipped_agent(shipped: tuple[object, object, list[object]]) -> None:
    import torch

    from rbsl_lab.teaching.recovery_views import SOURCES, action_values, eq10_objective, eq10_view, recovery_batch

    cfg, agent, _ = shipped
    batch = recovery_batch(agent, 32)
    assert float(batch.c.max()) <= 1.0 and batch.o.shape[0] == 32
    vals = action_values(agent, batch)
    assert list(vals) == list(SOURCES)
    with torch.no_grad():
        direct = agent.recovery.q_r(batch.o, batch.g, batch.u).double().numpy()  # type: ignore[attr-defined]
    assert np.allclose(vals["data action"]["Q_r"], direct)
    v = {"Q_r": np.array([2.0, 4.0]), "Q_C": np.array([0.5, 1.5])}
    assert eq10_objective(v, 10.0, 0.5) == pytest.approx(3.0 - 10.0 * 0.5)
    assert eq10_objective(v, 0.0, 0.5) == pytest.approx(3.0)
    fig = eq10_view(vals, 10.0, cfg.q_c_limit)  # type: ignore[attr-defined]
    scores = [eq10_objective(vals[s], 10.0, cfg.q_c_limit) for s in SOURCES]  # type: ignore[attr-defined]
    assert np.allclose(fig.data[0].y, scores)
    assert fig.layout.title.text.endswith(f"highest for {SOURCES[int(np.argmax(scores))]}")


def test_baseline_views() -> None:
    from rbsl_lab.algos.amlag import PIDLagrangian
    from rbsl_lab.teaching.baseline_views import baseline_weights, effective_share, pid_trace, pid_view

    f = {"A": np.array([-2.0, -0.5, 0.5]), "w": np.array([0.1, 0.2, 3.0])}
    w = baseline_weights(f)
    assert np.array_equal(w["GCSL"], np.ones(3))
    assert np.array_equal(w["WGCSL (eq. 7)"], f["w"])
    assert np.allclose(w["GoFAR form relu(A + 1)"], [0.0, 0.5, 1.5])
    assert effective_share(np.ones(5)) == pytest.approx(1.0)
    assert effective_share(np.array([0.0, 0.0, 0.0, 1.0])) == pytest.approx(0.25)
    errors = np.array([0.5, 0.5, -0.2, -0.2])
    pid = PIDLagrangian()
    assert np.allclose(pid_trace(errors), [pid.update(float(e)) for e in errors])
    lam = pid_trace(np.full(100, -1.0), ki=0.01, init=10.0)
    assert lam[0] == pytest.approx(0.01 * (1000.0 - 1.0)) and np.all(np.diff(lam) < 0)
    fig = pid_view(0.5, -0.5, 10, 0.003, n=20)
    assert len(fig.data[0].y) == 20 and fig.data[0].y[-1] == pytest.approx(
        pid_trace(np.where(np.arange(20) < 10, 0.5, -0.5))[-1]
    )


def test_results_views_tabulate_the_published_runs(capsys: pytest.CaptureFixture[str]) -> None:
    import numpy as np

    from rbsl_lab.results import PAPER_NAMES
    from rbsl_lab.teaching.results_views import PUBLISHED_STUDY, results_view, shipped_results_dirs, shipped_runs

    assert shipped_results_dirs() == [PUBLISHED_STUDY]  # the README's study, committed
    runs = shipped_runs()
    assert sorted({r["algo"] for r in runs}) == ["amlag", "gcsl", "gofar", "rbsl", "wgcsl"]
    assert len(runs) == 15
    fig = results_view("final")
    table = capsys.readouterr().out
    for algo in ("rbsl", "wgcsl", "amlag"):
        success = np.mean([r["final"]["eval/success"] for r in runs if r["algo"] == algo])
        cost = np.mean([r["final"]["eval/cost_return"] for r in runs if r["algo"] == algo])
        line = next(x for x in table.splitlines() if f" {algo} " in x)
        assert f"{success:.3f}" in line and f"{cost:.2f}" in line
        trace = next(t for t in fig.data if t.name == f"{PAPER_NAMES[algo]}: our runs (filled)")
        assert float(trace.x[0]) == pytest.approx(cost)


def test_variant_views_follow_the_config() -> None:
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.teaching.variant_views import limit_conversion_view, variant_differences

    rows = {r["switch"]: r for r in variant_differences("push", "1-0")}
    release = resolve_config("rbsl", "push", "1-0", variant="release")
    paper = resolve_config("rbsl", "push", "1-0")
    assert rows["qc_absorbing"] == {"switch": "qc_absorbing", "paper": True, "release": False}
    assert rows["alpha"]["release"] == release.alpha != paper.alpha
    assert "variant" not in rows and "seed" not in rows
    assert all(getattr(paper, k) != getattr(release, k) for k in rows)
    fig = limit_conversion_view(1.5)
    assert [t.text[0] for t in fig.data if t.mode == "markers+text"] == [
        f"{constraint_limit(1.5, 0.98, 50, True):.3f}",
        f"{constraint_limit(1.5, 0.98, 50, False):.3f}",
    ]
