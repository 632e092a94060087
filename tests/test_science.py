"""The study tools: table formats, the paper's grid, RbSL's trade-off over limits, the small budget's data cache."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from rbsl_lab.cli import main
from rbsl_lab.results import aggregate, collect, format_table, paper_cells, paper_table
from rbsl_lab.tradeoff import Point

PUBLISHED = Path(__file__).resolve().parents[1] / "results" / "readme" / "reach"


def run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


# ---- rbsl-lab table --format ----------------------------------------------------------------


def test_table_formats_carry_the_same_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    cells = aggregate(collect(PUBLISHED))
    code, text, _ = run_cli(["table", str(PUBLISHED)], capsys)
    assert code == 0 and text == format_table(cells) + "\n"
    code, md, _ = run_cli(["table", str(PUBLISHED), "--format", "markdown"], capsys)
    rows = [line for line in md.splitlines() if line.startswith("| ReachObstacle")]
    assert code == 0 and len(rows) == len(cells) == 5
    gcsl = next(r for r in rows if "| GCSL |" in r)
    c = next(c for c in cells if c.algo == "gcsl")
    assert f"{c.success_mean:.3f} ± {c.success_std:.3f}" in gcsl and f"{c.cost_mean:.2f} ± {c.cost_std:.2f}" in gcsl
    code, text_csv, _ = run_cli(["table", str(PUBLISHED), "--format", "csv"], capsys)
    parsed = list(csv.DictReader(io.StringIO(text_csv)))
    assert code == 0 and [r["algo"] for r in parsed] == [c.algo for c in cells]
    for r, c in zip(parsed, cells, strict=True):
        assert float(r["success_mean"]) == pytest.approx(c.success_mean, rel=1e-5)
        assert float(r["cost_mean"]) == pytest.approx(c.cost_mean, rel=1e-5)
        assert float(r["paper_success"]) == paper_table()[(c.task, c.mix, c.algo)].success
    # the bold marks: WGCSL has the best success, AM-lag the lowest cost
    assert [r["algo"] for r in parsed if r["best_success"] == "1"] == [max(cells, key=lambda c: c.success_mean).algo]
    assert [r["algo"] for r in parsed if r["lowest_cost"] == "1"] == [min(cells, key=lambda c: c.cost_mean).algo]


def test_table_latex_is_the_papers_wide_layout(capsys: pytest.CaptureFixture[str]) -> None:
    code, tex, _ = run_cli(["table", str(PUBLISHED), "--format", "latex"], capsys)
    assert code == 0
    lines = tex.splitlines()
    assert "paper's box" in lines[1]  # which box the costs are on
    assert lines[2] == "\\begin{tabular}{ll" + "rrr" * 5 + "}" and lines[-1] == "\\end{tabular}"
    body = [line for line in lines if line.startswith("ReachObstacle")]
    assert len(body) == 1
    cols = body[0].removesuffix(" \\\\").split(" & ")
    assert len(cols) == 2 + 3 * 5  # task, mix, then success and cost on both boxes per algorithm
    assert lines[4].count("\\multicolumn{3}{c}") == 5 and "AM-lag" in lines[4] and "RbSL" in lines[4]
    rbsl = next(c for c in aggregate(collect(PUBLISHED)) if c.algo == "rbsl")
    assert cols[-3] == f"{rbsl.success_mean:.3f} $\\pm$ {rbsl.success_std:.3f} (1.000)"
    assert sum(col.count("\\textbf{") for col in cols) == 2  # one best success, one lowest cost


def test_table_refuses_an_unreadable_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text("{not json")
    code, out, err = run_cli(["table", str(tmp_path), "--format", "csv"], capsys)
    assert code == 2 and out == ""
    assert err.strip() == f"rbsl-lab: error: {run / 'summary.json'}: not readable JSON (JSONDecodeError)"


# ---- sweep --mixes paper --------------------------------------------------------------------


def test_paper_mixes_expand_to_the_14_cells_of_table_1(tmp_path: Path) -> None:
    from rbsl_lab.sweep import plan

    reference = Path(__file__).resolve().parents[1] / "rbsl_lab" / "reference" / "paper_table1.csv"
    rows = list(csv.DictReader(reference.open()))
    assert len(paper_cells()) == len(rows) == 14
    items = plan(["gcsl"], ["reach", "push", "pickandplace", "slide"], ["paper"], [0], "smoke", "paper", tmp_path)
    got = sorted((it.cfg.task, it.cfg.mix) for it in items)
    assert got == sorted(paper_cells())
    assert {m for t, m in got if t == "reach"} == {"0.1-0.9", "0-1"}
    assert {m for t, m in got if t == "push"} == {"1-0", "0.5-0.5", "0.2-0.8", "0.1-0.9"}
    # an explicit list is used as given
    assert [it.cfg.mix for it in plan(["gcsl"], ["reach"], ["1-0"], [0], "smoke", "paper", tmp_path)] == ["1-0"]


# ---- trade-off over limits ------------------------------------------------------------------


def _pt(algo: str, label: str, limit: float | None, success: float, cost: float) -> Point:
    return Point("push", "0.5-0.5", label, algo, limit, 3, success, 0.0, cost, 0.0, 0.1 if algo == "rbsl" else 0.0)


def test_the_verdict_names_a_dominating_setting() -> None:
    from rbsl_lab.tradeoff import cheapest_at_least_as_successful, rbsl_curve, verdict

    points: list[Point] = [
        _pt("rbsl", "RbSL l=0.5", 0.5, 0.40, 4.0),
        _pt("rbsl", "RbSL l=1.5", 1.5, 0.60, 8.0),
        _pt("rbsl", "RbSL l=3", 3.0, 0.70, 12.0),
        _pt("rbsl", "RbSL pi_g alone", None, 0.66, 14.0),  # not monotone in the limit
        _pt("wgcsl", "WGCSL", None, 0.50, 9.0),
        _pt("amlag", "AM-lag", None, 0.65, 5.0),
        _pt("gofar", "GoFAR", None, 0.90, 20.0),
        _pt("gcsl", "GCSL", None, 0.10, 3.0),
    ]
    curve = rbsl_curve(points, "push", "0.5-0.5")
    assert [p.limit for p in curve] == [0.5, 1.5, 3.0]
    with_pi_g = rbsl_curve(points, "push", "0.5-0.5", with_pi_g=True)
    assert [p.label for p in with_pi_g][-1] == "RbSL pi_g alone"
    best = cheapest_at_least_as_successful(with_pi_g, 0.50)
    assert best is not None and best.label == "RbSL l=1.5"  # 0.60 >= 0.50 at 8.0, the cheapest such
    found = cheapest_at_least_as_successful(with_pi_g, 0.65)
    assert found is not None and found.label == "RbSL l=3"  # pi_g (0.66) is costlier than l=3 (0.70)
    assert cheapest_at_least_as_successful(with_pi_g, 0.95) is None
    lines = {line.split(" (")[0]: line for line in verdict(points, "push", "0.5-0.5")}
    assert set(lines) == {"WGCSL", "AM-lag", "GoFAR", "GCSL"}  # pi_g alone is on the curve (an infinite limit)
    assert lines["WGCSL"].endswith("below it: RbSL l=1.5 is at least as successful (0.600) and cheaper (8.00)")
    assert lines["AM-lag"].endswith(
        "above it: its cheapest setting at least as successful, RbSL l=3 (0.700), costs 12.00"
    )
    assert lines["GoFAR"].endswith(
        "more successful than every RbSL setting; RbSL's most successful (RbSL l=3: 0.700) is cheaper (12.00)"
    )
    assert "above it: its cheapest setting at least as successful, RbSL l=0.5 (0.400), costs 4.00" in lines["GCSL"]


def test_tradeoff_reevaluates_final_checkpoints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.evaluate import evaluate
    from rbsl_lab.train import load_agent, train

    study = tmp_path / "study"
    for algo in ("rbsl", "wgcsl"):
        train(resolve_config(algo, "reach", "0.1-0.9", 0, "smoke"), study / f"{algo}_reach_0.1-0.9_s0")
    run = study / "rbsl_reach_0.1-0.9_s0"
    code, out, err = run_cli(
        ["tradeoff", str(study), "--limits", "0.5,3", "--episodes", "3", "--out", str(tmp_path / "fig"), "--no-png"],
        capsys,
    )
    assert code == 0, err
    assert sorted(p.name for p in (run / "tradeoff").iterdir()) == ["limit0.5.json", "limit3.json", "pi_g.json"]
    rec = json.loads((run / "tradeoff" / "limit0.5.json").read_text())
    assert rec["limit"]["per_episode"] == 0.5 and rec["episodes"] == 3 and rec["checkpoint"] == "latest"
    cfg, agent, _ = load_agent(run, "latest", 0.5)
    again = evaluate(agent, "reach", 3, cfg.gamma)
    assert rec["metrics"]["eval/cost_return"] == pytest.approx(float(again.metrics["eval/cost_return"]))
    pi_g = json.loads((run / "tradeoff" / "pi_g.json").read_text())
    assert pi_g["limit"] is None and pi_g["metrics"]["eval/recovery_frac"] == 0.0
    assert "| RbSL l=0.5 | 1 |" in out and "| RbSL pi_g alone | 1 |" in out and "| WGCSL | 1 |" in out
    assert "- WGCSL (" in out
    html = (tmp_path / "fig" / "tradeoff_limits.html").read_text()
    assert 'src="plotly.min.js"' in html and "RbSL over limits l" in html and "RbSL pi_g alone" in html
    assert (tmp_path / "fig" / "plotly.min.js").stat().st_size > 1_000_000  # offline: plotly.js beside it
    table = list(csv.DictReader((tmp_path / "fig" / "tradeoff.csv").open()))
    assert [r["label"] for r in table] == ["WGCSL", "RbSL l=0.5", "RbSL l=3", "RbSL pi_g alone"]
    # a second call re-uses the stored results (same episodes): the files are not rewritten
    before = {p.name: p.stat().st_mtime_ns for p in (run / "tradeoff").iterdir()}
    assert run_cli(["tradeoff", str(study), "--limits", "0.5,3", "--episodes", "3", "--no-plot"], capsys)[0] == 0
    assert before == {p.name: p.stat().st_mtime_ns for p in (run / "tradeoff").iterdir()}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--limits", "0.5,x"], "--limits expects comma-separated numbers, got '0.5,x'"),
        (["--limits", "-1"], "the cost limit l must be in [0, 50] violations per episode, got -1.0"),
        (["--limits", "nan"], "the cost limit l must be in [0, 50] violations per episode, got nan"),
    ],
)
def test_tradeoff_bad_limits(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str) -> None:
    code, _, err = run_cli(["tradeoff", str(tmp_path), *args], capsys)
    assert code == 2 and err.strip() == f"rbsl-lab: error: {message}"


# ---- the small budget's dataset cache -------------------------------------------------------


def test_small_preset_reads_the_cache_and_says_how_to_fill_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.data.cache import cache_dir
    from rbsl_lab.train import default_data_dir

    monkeypatch.setenv("RBSL_LAB_CACHE", str(tmp_path / "cache"))
    assert cache_dir() == tmp_path / "cache" / "datasets" / "small"
    cfg = resolve_config("gcsl", "push", "1-0", 0, "small")
    assert default_data_dir(cfg) == cache_dir() and cfg.hidden == 256
    assert (cfg.goal_updates, resolve_config("gcsl", "slide", "1-0", 0, "small").goal_updates) == (40, 20)  # Push's own
    assert resolve_config("gcsl", "push", "1-0", 0, "tiny").goal_updates == 20
    assert default_data_dir(resolve_config("gcsl", "push", "1-0", 0, "tiny")).name == "datasets"
    code, _, err = run_cli(["train", "--algo", "gcsl", "--task", "push", "--mix", "1-0", "--preset", "small",
                            "--out", str(tmp_path / "r")], capsys)  # fmt: skip
    assert code == 2
    assert err.strip() == (
        f"rbsl-lab: error: {cache_dir() / 'push_expert.npz'}: no such dataset (make it with 'rbsl-lab datasets cache')"
    )


def test_the_committed_checksums_cover_every_small_dataset() -> None:
    from rbsl_lab.data.cache import SMALL_EPISODES, small_datasets

    items = small_datasets()
    assert [i.name for i in items] == [f"{t}_{p}.npz" for t in ("reach", "push", "pickandplace", "slide")
                                       for p in ("expert", "random")]  # fmt: skip
    assert all(i.sha256 is not None and len(i.sha256) == 64 for i in items)
    assert {i.collect.episodes for i in items} == {SMALL_EPISODES}
    assert {i.collect.seed for i in items if i.collect.policy == "expert"} == {10}


def test_cache_builds_deterministically_and_verifies(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from dataclasses import replace

    from rbsl_lab.data import cache
    from rbsl_lab.data.collect import collect
    from rbsl_lab.data.dataset import DatasetError, save

    # a 4-episode stand-in for the budget, its checksum taken from a build in another folder
    ref = tmp_path / "ref" / "reach_random.npz"
    real = next(i for i in cache.small_datasets(["reach"]) if i.collect.policy == "random")
    small = replace(real.collect, episodes=4)
    save(collect(small), ref)
    item = cache.CachedDataset("reach_random.npz", small, cache.file_sha256(ref))
    monkeypatch.setattr(cache, "small_datasets", lambda tasks=None: [item])
    folder = tmp_path / "cache"
    assert cache.ensure_cached(["reach"], folder, workers=2) == [folder / "reach_random.npz"]
    assert (folder / "reach_random.npz").read_bytes() == ref.read_bytes()  # 2 workers, same bytes
    assert json.loads((folder / "reach_random.json").read_text())["episodes"] == 4
    stamp = (folder / "reach_random.npz").stat().st_mtime_ns
    cache.ensure_cached(["reach"], folder)  # present and matching: not rebuilt
    assert (folder / "reach_random.npz").stat().st_mtime_ns == stamp
    # a changed file is refused with one line, and left as it is
    data = bytearray((folder / "reach_random.npz").read_bytes())
    data[-30] ^= 0xFF
    (folder / "reach_random.npz").write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=r"reach_random.npz: checksum [0-9a-f]{12}\.\.\. differs from the committed"):
        cache.ensure_cached(["reach"], folder)
    assert (folder / "reach_random.npz").read_bytes() == bytes(data)
    assert np.frombuffer(bytes(data), np.uint8).size == len(ref.read_bytes())


# ---- the ablation's switches ----------------------------------------------------------------


def test_ablation_switches_no_filtering_and_no_penalty(tmp_path: Path) -> None:
    import torch

    from rbsl_lab.algos.recovery import negative_action_penalty
    from rbsl_lab.data import load
    from rbsl_lab.data.catalog import shipped_datasets_dir
    from rbsl_lab.data.recovery import recovery_dataset, recovery_mask

    ds = load(shipped_datasets_dir() / "reach_expert.npz")
    paper = recovery_mask(ds.r, ds.c, ds.source, ds.task, "paper")
    assert 0 < paper.sum() < ds.n_episodes  # the paper's filter keeps some episodes
    assert recovery_dataset(ds, "none").n_episodes == ds.n_episodes
    q = torch.tensor([[1.0, -2.0], [3.0, 0.5]])
    assert negative_action_penalty(q, "none").item() == 0.0
    assert negative_action_penalty(q, "zero_target").item() == pytest.approx((1 + 4 + 9 + 0.25) / 4)
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.train import train

    summary = train(resolve_config("rbsl", "reach", "0.1-0.9", 0, "smoke", neg_penalty="none"), tmp_path / "r")
    lines = [json.loads(x) for x in (tmp_path / "r" / "metrics.jsonl").read_text().splitlines()]
    assert all(m["loss/neg_penalty"] == 0.0 for m in lines if "loss/neg_penalty" in m)
    assert any("loss/neg_penalty" in m for m in lines) and np.isfinite(summary["final"]["eval/success"])


def test_ablation_plan_is_one_switch_from_the_default(tmp_path: Path) -> None:
    from dataclasses import fields

    from rbsl_lab.ablation import ABLATIONS, plan_ablation
    from rbsl_lab.errors import InvalidOptionError

    items = plan_ablation(tmp_path, "reach", "0-1", [0, 1], "tiny")
    assert len(items) == 2 * len(ABLATIONS) == 16
    default = {it.cfg.seed: it.cfg for it in items if it.run_dir.parent.name == "default"}
    for it in items:
        assert it.run_dir == tmp_path / it.run_dir.parent.name / f"rbsl_reach_0-1_s{it.cfg.seed}"
        base = default[it.cfg.seed]
        changed = {f.name for f in fields(base) if getattr(base, f.name) != getattr(it.cfg, f.name)}
        assert changed == set(ABLATIONS[it.run_dir.parent.name][1])  # exactly its own switch
    assert plan_ablation(tmp_path, "reach", "0-1", [0], "tiny", {"cycles": 7})[3].cfg.cycles == 7
    with pytest.raises(InvalidOptionError, match="unknown ablation entr"):
        plan_ablation(tmp_path, "reach", "0-1", [0], names=["minus_everything"])


def test_ablation_rows_average_each_folder(tmp_path: Path) -> None:
    from rbsl_lab.ablation import ablation_rows, to_markdown

    def final(s: float, c: float) -> dict[str, float]:
        return {"eval/success": s, "eval/cost_return": c, "eval/recovery_frac": 0.1}

    for name, values in {"default": [(0.8, 4.0), (0.6, 6.0)], "minus_eps": [(0.5, 9.0), (0.7, 7.0)]}.items():
        for seed, (s, c) in enumerate(values):
            run = tmp_path / name / f"rbsl_reach_0-1_s{seed}"
            (run / "tradeoff").mkdir(parents=True)
            (run / "summary.json").write_text(json.dumps({"final": final(s, c)}))
            if name == "default":
                (run / "tradeoff" / "pi_g.json").write_text(json.dumps({"metrics": final(s + 0.1, c + 4)}))
    ref = tmp_path / "wgcsl_reference" / "wgcsl_reach_0-1_s0"
    ref.mkdir(parents=True)
    (ref / "summary.json").write_text(json.dumps({"final": final(0.9, 11.0)}))
    rows = ablation_rows(tmp_path)
    assert [r.name for r in rows] == ["default", "minus_switching", "minus_eps", "wgcsl_reference"]
    assert (rows[-1].seeds, rows[-1].cost) == (1, 11.0)
    assert rows[0].success == pytest.approx(0.7) and (rows[0].cost, rows[0].cost_std) == (5.0, 1.0)
    assert rows[1].success == pytest.approx(0.8) and rows[1].cost == 9.0
    md = to_markdown(rows).splitlines()
    assert md[2].startswith("| RbSL (paper variant, every part on) | 2 | 0.700 ± 0.100 | 5.00 ± 1.00 |")
    assert md[2].endswith("| 0.800 / 9.00 |") and md[3].endswith("|  |")  # pi_g column; none for pi_g's own row
    assert md[4].endswith("| -0.100 | +3.00 |  |")


def test_budget_and_times_tables(tmp_path: Path) -> None:
    import importlib.util

    path = Path(__file__).resolve().parents[1] / "scripts" / "study_tables.py"
    spec = importlib.util.spec_from_file_location("study_tables", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    data = tmp_path / "data"
    data.mkdir()
    study = tmp_path / "budget"
    for task, expert, successes in (("push", 0.94, (0.5, 0.4)), ("slide", 0.36, (0.2, 0.2))):
        (data / f"{task}_expert.json").write_text(json.dumps({"success_rate": expert}))
        for seed, s in enumerate(successes):
            run = study / f"gcsl_{task}_1-0_s{seed}"
            run.mkdir(parents=True)
            final = {"eval/success": s, "eval/cost_return": 5.0, "eval/recovery_frac": 0.0}
            summary = {"task": task, "mix": "1-0", "algo": "gcsl", "seed": seed, "final": final,
                       "best": {"metrics": final}, "wall_seconds_last_session": 120.0 + 60 * seed}  # fmt: skip
            (run / "summary.json").write_text(json.dumps(summary))
            t0 = 1000.0 if task == "push" else 100_000.0  # slide's runs in a later session
            (run / "status.json").write_text(json.dumps({"started": t0 + 60 * seed, "ended": t0 + 200 + 60 * seed}))
    table = mod.budget(study, data).splitlines()
    assert table[2] == "| PushObstacle | 0.940 | 0.470 | 0.450 ± 0.050 | 2 | no |"
    assert table[3] == "| SlideObstacle | 0.360 | 0.180 | 0.200 ± 0.000 | 2 | yes |"
    times = mod.times([study])
    assert "| budget | gcsl | push | 1-0 | 2 | 2.5 (2.0-3.0) |" in times
    # busy time: the union of [1000, 1260] and [100000, 100260], 520 s (not the 1,650 minutes between)
    assert "- budget: 4 runs; the machine was busy with them for 9 minutes" in times


def test_sweep_at_small_builds_the_missing_datasets(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from dataclasses import replace

    from rbsl_lab.data import cache
    from rbsl_lab.data.collect import collect
    from rbsl_lab.data.dataset import save

    monkeypatch.setenv("RBSL_LAB_CACHE", str(tmp_path / "cache"))
    real = cache.small_datasets(["reach"])[0]
    assert real.name == "reach_expert.npz"
    small = replace(real.collect, episodes=3)
    save(collect(small), tmp_path / "ref" / "reach_expert.npz")
    item = cache.CachedDataset(real.name, small, cache.file_sha256(tmp_path / "ref" / "reach_expert.npz"))
    monkeypatch.setattr(cache, "small_datasets", lambda tasks=None: [item])
    tiny = ["cycles=2", "eval_every=1", "eval_episodes=1", "final_episodes=1", "hidden=16", "goal_updates=1"]
    argv = ["sweep", "--algos", "gcsl", "--tasks", "reach", "--mixes", "1-0", "--seeds", "0", "--preset", "small",
            "--workers", "1", "--out", str(tmp_path / "runs")] + [a for s in tiny for a in ("--set", s)]  # fmt: skip
    code, _, err = run_cli(argv, capsys)
    assert code == 0, err
    built = cache.cache_dir() / "reach_expert.npz"
    assert built.read_bytes() == (tmp_path / "ref" / "reach_expert.npz").read_bytes()
    data = json.loads((tmp_path / "runs" / "gcsl_reach_1-0_s0" / "data.json").read_text())
    assert data["data_dir"] == str(cache.cache_dir().resolve()) and data["episodes"] == 3
