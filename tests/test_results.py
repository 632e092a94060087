"""Results tables from hand-made run summaries: mean and population std over seeds, goal progress."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from rbsl_lab.results import aggregate, format_table


def _summary(seed: int, success: float, cost: float, progress: float | None, algo: str = "rbsl") -> dict[str, object]:
    final = {"eval/success": success, "eval/cost_return": cost, "eval/recovery_frac": 0.1 * seed}
    if progress is not None:
        final["eval/goal_progress"] = progress
    best = {"cycle": 10, "metrics": {**final, "eval/success": success + 0.1}}
    return {"task": "push", "mix": "0.5-0.5", "algo": algo, "variant": "paper", "seed": seed, "final": final,
            "best": best}  # fmt: skip


def test_aggregate_means_and_population_std() -> None:
    rows = [_summary(0, 0.2, 4.0, 0.5), _summary(1, 0.4, 8.0, 0.7), _summary(0, 0.0, 1.0, None, algo="wgcsl")]
    rbsl, wgcsl = sorted(aggregate(rows), key=lambda c: c.algo)
    assert (rbsl.algo, rbsl.seeds) == ("rbsl", (0, 1))
    # by hand: success mean 0.3, population std 0.1; cost 6 +- 2; progress 0.6; recovery (0 + 0.1) / 2
    assert (rbsl.success_mean, rbsl.success_std) == pytest.approx((0.3, 0.1))
    assert (rbsl.cost_mean, rbsl.cost_std) == pytest.approx((6.0, 2.0))
    assert rbsl.progress_mean == pytest.approx(0.6)
    assert rbsl.recovery_frac == pytest.approx(0.05)
    assert math.isnan(wgcsl.progress_mean)  # a run written before goal progress existed
    best = next(c for c in aggregate(rows, "best") if c.algo == "rbsl")
    assert best.success_mean == pytest.approx(0.4)
    text = format_table(aggregate(rows))
    line = next(x for x in text.splitlines() if " rbsl " in x)
    assert "0.300 +-0.100" in line and "6.00 +-2.00" in line and "0.600" in line
    # the paper's own numbers for PushObstacle 0.5-0.5 RbSL sit beside ours
    assert "0.883" in line and "0.553" in line


def _write_run(study: Path, name: str, success: float, cost: float, pi_g: tuple[float, float] | None = None) -> None:
    import json

    run = study / name
    run.mkdir(parents=True)
    (run / "summary.json").write_text(json.dumps({"final": {"eval/success": success, "eval/cost_return": cost}}))
    if pi_g is not None:
        rec = {"limit": None, "final": {"eval/success": pi_g[0], "eval/cost_return": pi_g[1]}}
        (run / "evals_readme_pi_g.json").write_text(json.dumps(rec))


def test_rbsl_evaluations_and_measured_effects_read_published_runs(tmp_path: Path) -> None:
    from rbsl_lab.results import rbsl_evaluations
    from rbsl_lab.teaching.variant_views import measured_effects

    _write_run(tmp_path / "reach", "rbsl_reach_0.1-0.9_s0", 0.8, 9.0, pi_g=(0.9, 10.0))
    _write_run(tmp_path / "reach", "rbsl_reach_0.1-0.9_s1", 0.6, 7.0, pi_g=(0.7, 12.0))
    _write_run(tmp_path / "reach", "wgcsl_reach_0.1-0.9_s0", 0.1, 1.0)  # not RbSL: left out
    _write_run(tmp_path / "reach_release", "rbsl_reach_0.1-0.9_s0_release", 0.5, 3.0)
    assert [e["eval/success"] for e in rbsl_evaluations(tmp_path / "reach")] == [0.8, 0.6]
    assert [e["eval/cost_return"] for e in rbsl_evaluations(tmp_path / "reach", "pi_g")] == [10.0, 12.0]
    assert rbsl_evaluations(tmp_path / "push") == []
    rows = measured_effects(tmp_path)
    # by hand: RbSL 0.7 / 8.00 over two seeds; release 0.5 / 3.00; pi_g alone 0.8 / 11.00
    assert rows == [
        {"switch": "all of them (--variant release)", "cell": "ReachObstacle 0.1-0.9, tiny",
         "default": "0.700 / 8.00", "changed": "0.500 / 3.00", "seeds": "2"},
        {"switch": "switching off (pi_g alone; paper variant)", "cell": "ReachObstacle 0.1-0.9, tiny",
         "default": "0.700 / 8.00", "changed": "0.800 / 11.00", "seeds": "2"},
    ]  # fmt: skip


@pytest.mark.parametrize("study", ["reach", "reach_filtering", "reach_release", "push_tiny", "push"])
def test_published_tables_rebuild_from_the_committed_run_files(study: str) -> None:
    """results/readme/<study>/table.txt is what rbsl-lab table prints for the committed summaries."""
    from rbsl_lab.results import collect

    root = Path(__file__).resolve().parents[1] / "results" / "readme" / study
    assert format_table(aggregate(collect(root))) == (root / "table.txt").read_text().rstrip("\n")


RESULTS = Path(__file__).resolve().parents[1] / "results"


@pytest.mark.parametrize("study", ["budget", "figure3"])
def test_study_tables_rebuild_from_the_committed_run_files(study: str) -> None:
    """results/<study>/table.txt is what rbsl-lab table prints for the committed summaries."""
    from rbsl_lab.results import collect

    root = RESULTS / study
    assert format_table(aggregate(collect(root))) == (root / "table.txt").read_text().rstrip("\n")


def test_tradeoff_ablation_and_budget_tables_rebuild() -> None:
    """The trade-off, ablation and budget tables of results/ from the committed files alone."""
    import importlib.util

    from rbsl_lab.ablation import ablation_rows
    from rbsl_lab.ablation import to_markdown as ablation_markdown
    from rbsl_lab.tradeoff import to_markdown as tradeoff_markdown
    from rbsl_lab.tradeoff import tradeoff_points

    figure3 = RESULTS / "figure3"
    assert tradeoff_markdown(tradeoff_points(figure3)) == (figure3 / "tradeoff.md").read_text()
    for study in ("ablation_reach", "ablation_push"):
        assert ablation_markdown(ablation_rows(RESULTS / study)) == (RESULTS / study / "ablation.md").read_text()
    spec = importlib.util.spec_from_file_location("study_tables", RESULTS.parent / "scripts" / "study_tables.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    budget = RESULTS / "budget"
    assert mod.budget(budget, budget / "cards") == (budget / "budget.md").read_text()


def _study_tables() -> Any:
    """scripts/study_tables.py as a module (it is a script, not part of the package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("study_tables", RESULTS.parent / "scripts" / "study_tables.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_pair_table_sets_two_ways_seed_by_seed_with_the_spread_verdict(tmp_path: Path) -> None:
    import json

    def run(root: Path, seed: int, success: float, cost: float, algo: str = "rbsl") -> None:
        metrics = {"eval/success": success, "eval/cost_return": cost, "eval/recovery_frac": 0.1}
        d = root / f"{algo}_push_0.5-0.5_s{seed}"
        d.mkdir(parents=True)
        summary = {"algo": algo, "task": "push", "mix": "0.5-0.5", "seed": seed, "variant": "paper",
                   "final": metrics, "best": {"metrics": metrics}}  # fmt: skip
        (d / "summary.json").write_text(json.dumps(summary))

    for seed, (s, c) in enumerate([(0.4, 10.0), (0.5, 12.0), (0.6, 14.0)]):
        run(tmp_path / "a", seed, s, c)
    for seed, (s, c) in enumerate([(0.1, 11.0), (0.2, 13.0)]):  # seed 2 unfinished under b
        run(tmp_path / "b", seed, s, c)
    run(tmp_path / "b", 0, 0.9, 1.0, algo="wgcsl")  # another cell: left out
    out = _study_tables().pair("rbsl", "push", "0.5-0.5", ("fp32", [tmp_path / "a"]), ("bf16", [tmp_path / "b"]))
    lines = out.splitlines()
    assert lines[0].startswith("| RbSL, PushObstacle 0.5-0.5, seeds 0, 1 |")
    # by hand: a over seeds 0, 1: 0.45 +- 0.05, 11.00 +- 1.00; b: 0.15 +- 0.05, 12.00 +- 1.00
    assert lines[2] == "| fp32 | 0.40, 0.50 | 0.450 ± 0.050 | 10.00, 12.00 | 11.00 ± 1.00 |"
    assert lines[3] == "| bf16 | 0.10, 0.20 | 0.150 ± 0.050 | 11.00, 13.00 | 12.00 ± 1.00 |"
    assert "- success: bf16 minus fp32 is -0.300, outside the seed-to-seed spread (the larger std: 0.050)" in lines
    assert "- cost return: bf16 minus fp32 is +1.000, within the seed-to-seed spread (the larger std: 1.000)" in lines
    one = _study_tables().pair("wgcsl", "push", "0.5-0.5", ("b", [tmp_path / "b"]), ("b again", [tmp_path / "b"]))
    assert one.splitlines()[-1] == "- one seed: b again minus b is +0.000 in success, +0.00 in cost"


def test_machines_bf16_and_onednn_tables_rebuild() -> None:
    """machines.md, bf16.md and onednn.md (results/) from the committed run files."""
    mod = _study_tables()
    machines = "".join(
        mod.pair(algo, "push", "0.5-0.5", ("figure3's run", [RESULTS / "figure3"]),
                 (f"ablation_push/{sub}'s run", [RESULTS / "ablation_push" / sub]))
        for algo, sub in (("rbsl", "default"), ("wgcsl", "wgcsl_reference"))
    )  # fmt: skip
    assert machines == (RESULTS / "ablation_push" / "machines.md").read_text()
    one_machine = [RESULTS / "ablation_push" / "default"]
    bf16 = (
        mod.pair("rbsl", "push", "0.5-0.5", ("float32: ablation_push default", one_machine),
                 ("bf16=true", [RESULTS / "bf16_push"]))
        + "\n"
        + mod.pair("rbsl", "push", "0.5-0.5", ("float32: figure3", [RESULTS / "figure3"]),
                   ("bf16=true", [RESULTS / "bf16_push"]))
    )  # fmt: skip
    assert bf16 == (RESULTS / "bf16_push" / "bf16.md").read_text()
    onednn = mod.pair("rbsl", "push", "0.5-0.5", ("float32 on MKL: ablation_push default", one_machine),
                      ("onednn=true", [RESULTS / "onednn_push"]))  # fmt: skip
    assert onednn == (RESULTS / "onednn_push" / "onednn.md").read_text()


def test_false_alarms_of_the_spread_rule() -> None:
    """Both ways from one distribution: the rule still calls about 29 % of single numbers "outside"."""
    out = _study_tables().false_alarms(seeds=3, trials=50_000).splitlines()
    one = float(out[1].rsplit(" ", 1)[1])
    either = float(out[2].rsplit(" ", 1)[1])
    assert 0.27 < one < 0.31 and 0.47 < either < 0.53
    # more seeds, fewer false alarms
    assert float(_study_tables().false_alarms(seeds=8, trials=50_000).splitlines()[1].rsplit(" ", 1)[1]) < one
