"""Runs grouped by their whole config: smoke, smoke with an override and tiny are three cells, a copy counts once."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import pytest

from rbsl_lab.algos.config import config_overrides, resolve_config, run_identity
from rbsl_lab.errors import InvalidOptionError
from rbsl_lab.results import aggregate, collect, filter_rows
from rbsl_lab.table_formats import render_table, summary_rows
from rbsl_lab.tradeoff import tradeoff_points


def _metrics(success: float, cost: float, release: float | None) -> dict[str, float]:
    m = {"eval/success": success, "eval/cost_return": cost, "eval/recovery_frac": 0.0, "eval/goal_progress": 0.5}
    if release is not None:
        m |= {"eval/cost_return_paper": cost, "eval/cost_return_release": release}
    return m


def write_run(
    root: Path,
    name: str,
    seed: int,
    success: float,
    cost: float,
    *,
    preset: str = "smoke",
    release: float | None = None,
    algo: str = "wgcsl",
    **overrides: Any,
) -> Path:
    """A finished run directory by hand: its resolved config and a summary of fixed numbers."""
    cfg = resolve_config(algo, "push", "0.5-0.5", seed, preset, **overrides)
    run = root / name
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps(cfg.to_dict()))
    final = _metrics(success, cost, release)
    summary = {"algo": algo, "task": "push", "mix": "0.5-0.5", "seed": seed, "preset": preset, "variant": "paper",
               "final": final, "best": {"cycle": 2, "metrics": final}}  # fmt: skip
    (run / "summary.json").write_text(json.dumps(summary))
    return run


@pytest.fixture()
def mixed_root(tmp_path: Path) -> Path:
    """Smoke (2 seeds), smoke with --set cycles=40 (2 seeds), tiny (1 seed), and a copy of a smoke run."""
    write_run(tmp_path, "smoke/s0", 0, 0.2, 4.0, release=1.0)
    write_run(tmp_path, "smoke/s1", 1, 0.4, 8.0, release=3.0)
    write_run(tmp_path, "smoke_copy/s0", 0, 0.2, 4.0, release=1.0, threads=2)  # threads: the same run
    write_run(tmp_path, "smoke40/s0", 0, 0.6, 10.0, release=5.0, cycles=40)
    write_run(tmp_path, "smoke40/s1", 1, 0.8, 12.0, release=7.0, cycles=40)
    write_run(tmp_path, "tiny/s0", 0, 0.9, 20.0, preset="tiny")  # written before both boxes: no release figure
    return tmp_path


def test_identity_is_the_config_but_the_seed_and_what_cannot_change_results() -> None:
    a = resolve_config("rbsl", "push", "0.5-0.5", 0, "smoke")
    assert run_identity(a) == run_identity(resolve_config("rbsl", "push", "0.5-0.5", 3, "smoke", threads=4))
    assert run_identity(a) == run_identity(resolve_config("rbsl", "push", "0.5-0.5", 0, "smoke", side_threads=True))
    assert run_identity(a) != run_identity(resolve_config("rbsl", "push", "0.5-0.5", 0, "smoke", cycles=40))
    assert run_identity(a) != run_identity(resolve_config("rbsl", "push", "0.5-0.5", 0, "smoke", bf16=True))
    assert run_identity(a) != run_identity(resolve_config("rbsl", "push", "0.5-0.5", 0, "tiny"))
    assert config_overrides(resolve_config("rbsl", "push", "0.5-0.5", 0, "smoke", cycles=40, threads=3)) == {
        "cycles": 40
    }
    # a release-variant run is its variant, not an override
    assert config_overrides(resolve_config("rbsl", "push", "0.5-0.5", 0, "tiny", "release")) == {}


def test_three_identities_are_three_cells_and_a_copy_counts_once(mixed_root: Path) -> None:
    cells = aggregate(collect(mixed_root))
    assert [(c.preset, c.overrides, c.seeds) for c in cells] == [
        ("smoke", "", (0, 1)),
        ("smoke", "cycles=40", (0, 1)),
        ("tiny", "", (0,)),
    ]
    smoke = cells[0]
    # by hand: the copy is left out, so (0.2 + 0.4) / 2 and (4 + 8) / 2, not (0.2 + 0.2 + 0.4) / 3
    assert (smoke.success_mean, smoke.cost_mean, smoke.cost_std) == pytest.approx((0.3, 6.0, 2.0))
    assert smoke.other_cost_mean == pytest.approx(2.0)  # release box: (1 + 3) / 2
    assert smoke.duplicates == ((str(mixed_root / "smoke_copy/s0"), str(mixed_root / "smoke/s0")),)
    release = aggregate(collect(mixed_root), cost_box="release")
    assert [c.cost_mean for c in release[:2]] == pytest.approx([2.0, 6.0])
    assert release[2].cost_mean != release[2].cost_mean  # nan: the tiny run was never scored on it


def test_every_table_format_shows_the_config_of_each_cell(mixed_root: Path) -> None:
    rows = collect(mixed_root)
    text = render_table(rows, "text")
    lines = text.splitlines()
    assert "the paper's box" in lines[1]
    cell_lines = [x for x in lines if x.startswith("PushObstacle")]
    assert len(cell_lines) == 3
    assert " smoke " in cell_lines[0] and " smoke [1] " in cell_lines[1] and " tiny " in cell_lines[2]
    assert "[1] cycles=40" in lines
    assert any("duplicate run counted once" in x and "smoke_copy" in x for x in lines)
    # one seed: no spread; a box it was not scored on: "-"
    assert "0.900" in cell_lines[2] and "0.900 +-" not in cell_lines[2] and " - " in cell_lines[2]
    md = render_table(rows, "markdown")
    assert "| smoke [1] |" in md and "- [1] cycles=40" in md
    got = list(csv.DictReader(io.StringIO(render_table(rows, "csv"))))
    assert [(r["preset"], r["overrides"], r["seeds"]) for r in got] == [
        ("smoke", "", "0 1"), ("smoke", "cycles=40", "0 1"), ("tiny", "", "0")
    ]  # fmt: skip
    assert got[0]["duplicates_left_out"] == str(mixed_root / "smoke_copy/s0")
    assert [r["cost_mean"] for r in got] == ["6", "11", "20"] and got[2]["other_cost_mean"] == ""
    tex = render_table(rows, "latex")
    assert "WGCSL smoke [1]" in tex and "[1] cycles=40" in tex
    release = render_table(rows, "text", cost_box="release")
    assert "the release's box" in release.splitlines()[1]


def test_where_keeps_the_runs_of_a_config_value(mixed_root: Path) -> None:
    rows = collect(mixed_root)
    assert {r["config"]["preset"] for r in filter_rows(rows, ["preset=tiny"])} == {"tiny"}
    assert len(filter_rows(rows, ["cycles=40"])) == 2
    assert len(filter_rows(rows, ["preset=smoke", "seed=1"])) == 2
    assert filter_rows(rows, ["mix=0.50-0.50", "cycles=40", "seed=0"])[0]["run_dir"].endswith("smoke40/s0")
    for bad in (["presetsmoke"], ["nope=1"], ["cycles=many"]):
        with pytest.raises(InvalidOptionError):
            filter_rows(rows, bad)


def test_tui_summary_rows_and_tradeoff_keep_the_three_cells(mixed_root: Path) -> None:
    rows = summary_rows(mixed_root)
    assert [(r.config, len(r.cell.seeds)) for r in rows] == [("smoke", 2), ("smoke [1]", 2), ("tiny", 1)]
    # marks compare cells of one config only: each is alone in its block, so nothing is marked
    assert not any(r.best_success or r.lowest_cost for r in rows)
    points = tradeoff_points(mixed_root)
    assert [(p.label, p.seeds) for p in points] == [
        ("WGCSL smoke", 2), ("WGCSL smoke cycles=40", 2), ("WGCSL tiny", 1)
    ]  # fmt: skip
    assert [p.cost for p in tradeoff_points(mixed_root, cost_box="release")][:2] == pytest.approx([2.0, 6.0])


def test_table_cli_where_and_cost_box(mixed_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rbsl_lab.cli import main

    assert main(["table", str(mixed_root), "--where", "preset=tiny", "--cost-box", "release"]) == 0
    out = capsys.readouterr().out
    assert "the release's box" in out and sum(x.startswith("PushObstacle") for x in out.splitlines()) == 1
    assert main(["table", str(mixed_root), "--where", "preset=paper"]) != 0
    err = capsys.readouterr().err
    assert "no finished run matches --where preset=paper" in err and len(err.strip().splitlines()) == 1


@pytest.mark.asyncio
async def test_the_apps_summary_shows_three_cells_with_their_configs(mixed_root: Path) -> None:
    from textual.widgets import DataTable, Static

    from rbsl_lab.tui.app import RbslApp
    from rbsl_lab.tui.screens.summary import SummaryScreen

    app = RbslApp(mixed_root, refresh_interval=0.1, limit=1)
    async with app.run_test(size=(80, 30)) as pilot:
        for _ in range(100):
            await pilot.pause(0.05)
            if len(app.rows) == 6:
                break
        await pilot.press("s")
        screen = app.screen
        assert isinstance(screen, SummaryScreen)
        table = screen.query_one("#table", DataTable)
        for _ in range(100):
            await pilot.pause(0.05)
            if table.row_count:
                break
        rows = [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]
        assert [(r[2], r[3]) for r in rows] == [("smoke", "2"), ("smoke [1]", "2"), ("tiny", "1")]
        assert rows[0][4].startswith("0.300±0.100") and rows[0][5].startswith("6.00±2.00")
        legend = str(screen.query_one("#legend", Static).render())
        assert "[1] cycles=40" in legend and "duplicate run counted once" in legend
        await pilot.press("c")  # the release's box
        for _ in range(100):
            await pilot.pause(0.05)
            if "release" in str(screen.query_one("#which", Static).render()):
                break
        await pilot.pause(0.2)
        rows = [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]
        assert [r[5].split()[0] for r in rows] == ["2.00±1.00", "6.00±1.00", "-"]
