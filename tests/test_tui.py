"""Pilot tests of ``rbsl-lab tui``: every screen and flow, driven by keys as a user would."""

from __future__ import annotations

import argparse
import asyncio
import csv
import gc
import io
import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from textual.pilot import Pilot
from textual.widgets import Button, DataTable, Input, Label, Select, Static, TabbedContent
from textual.worker import WorkerCancelled
from tui_fixtures import eval_metrics, make_datasets, make_gallery, make_run

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.results import aggregate, collect
from rbsl_lab.run_state import process_start_time, read_state
from rbsl_lab.train import train
from rbsl_lab.tui.app import RbslApp
from rbsl_lab.tui.launcher import Launcher
from rbsl_lab.tui.screens.datasets import DatasetsScreen
from rbsl_lab.tui.screens.detail import ActionProgress, DetailScreen, load_run
from rbsl_lab.tui.screens.dialogs import ConfirmCancelScreen, EvalScreen, QuitScreen
from rbsl_lab.tui.screens.help import HelpScreen
from rbsl_lab.tui.screens.new_run import NewRunScreen
from rbsl_lab.tui.screens.runs import RunsScreen
from rbsl_lab.tui.screens.summary import SummaryScreen
from rbsl_lab.tui.summary_table import summary_rows, to_csv, to_markdown
from rbsl_lab.tui.widgets.chart import LineChart

pytestmark = pytest.mark.asyncio
SIZE = (120, 40)


async def settle(pilot: Pilot[None]) -> None:
    """Let the workers finish and the messages they posted be handled."""
    for _ in range(3):
        try:
            await pilot.app.workers.wait_for_complete()
        except WorkerCancelled:  # an exclusive worker replaced by a newer one: wait for that one
            continue
        await pilot.pause()


async def wait_until(pilot: Pilot[None], cond: Callable[[], bool], timeout: float = 600.0) -> None:
    """Wait for ``cond``, giving up after ``timeout`` seconds: bounds generous enough for a machine
    whose cores are all busy (a run's process then takes minutes to import and train), never timings."""
    deadline = time.monotonic() + timeout
    while not cond():
        app = pilot.app
        rows = app.rows if isinstance(app, RbslApp) else None
        assert time.monotonic() < deadline, f"timed out: {[n.message for n in app._notifications]} {rows}"
        await asyncio.sleep(0.05)
        await pilot.pause()


def states(app: RbslApp) -> dict[str, str]:
    return {r.key: r.state for r in app.rows}


def table_keys(app: RbslApp) -> list[str]:
    table = app.screen.query_one("#runs", DataTable)
    return [str(r.key.value) for r in table.ordered_rows]  # in display order


async def fill_form(pilot: Pilot[None], **fields: str) -> None:
    screen = pilot.app.screen
    assert isinstance(screen, NewRunScreen)
    for name, value in fields.items():
        if name in ("preset", "variant"):
            screen.query_one(f"#{name}", Select).value = value
        else:
            screen.query_one(f"#{name}", Input).value = value
    await settle(pilot)


def error_of(app: RbslApp, name: str) -> str:
    label = app.screen.query_one(f"#{name}-error", Label)
    return str(label.render()) if label.display else ""


async def test_runs_screen_lists_every_state_and_unreadable_never_crashes(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    (tmp_path / "broken_metrics").mkdir()
    (tmp_path / "broken_metrics" / "config.json").write_text(
        json.dumps(resolve_config("gcsl", "push", "0.5-0.5", 0, "smoke").to_dict())
    )
    (tmp_path / "broken_metrics" / "metrics.jsonl").write_bytes(b'{"kind": "eval", \xff\xfe broken\n')
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert states(app) == {
            "amlag_reach_0.1-0.9_s0": "cancelled",
            "broken_metrics": "unreadable",
            "broken_run": "unreadable",
            "gcsl_reach_0.1-0.9_s0": "failed",
            "gofar_reach_0.1-0.9_s0": "interrupted",
            "rbsl_reach_0.1-0.9_s0": "done",
            "rbsl_reach_0.1-0.9_s1": "done",
            "wgcsl_reach_0.1-0.9_s0": "done",
            "wgcsl_reach_0.1-0.9_s1": "done",
        }
        row = {r.key: r for r in app.rows}
        assert "config.json: unreadable (JSONDecodeError)" in str(row["broken_run"].error)
        assert "metrics.jsonl: unreadable" in str(row["broken_metrics"].error)
        assert (row["rbsl_reach_0.1-0.9_s0"].success, row["rbsl_reach_0.1-0.9_s0"].cost) == (0.85, 3.5)
        assert row["gofar_reach_0.1-0.9_s0"].eval_label == "cycle 4"
        # the highlighted run's error line is shown under the table
        table = app.screen.query_one("#runs", DataTable)
        table.move_cursor(row=table_keys(app).index("gcsl_reach_0.1-0.9_s0"))
        await pilot.pause()
        assert "DatasetError: datasets/reach_expert.npz" in str(app.screen.query_one("#info", Static).render())
        # opening an unreadable run shows its error, and the app goes on
        table.move_cursor(row=table_keys(app).index("broken_run"))
        await pilot.press("enter")
        await settle(pilot)
        assert isinstance(app.screen, DetailScreen)
        assert "not a valid run config" in str(app.screen.query_one("#results", Static).render())
        await pilot.press("escape")
        assert isinstance(app.screen, RunsScreen)


async def test_filter_and_sort(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        screen = app.screen
        screen.query_one("#algo", Select).value = "wgcsl"
        await settle(pilot)
        assert table_keys(app) == ["wgcsl_reach_0.1-0.9_s0", "wgcsl_reach_0.1-0.9_s1"]
        await pilot.press("escape")  # clears the filters
        screen.query_one("#state", Select).value = "done"
        await settle(pilot)
        assert len(table_keys(app)) == 4
        await pilot.press("escape", "slash", *"s1")  # free text
        await settle(pilot)
        assert table_keys(app) == ["rbsl_reach_0.1-0.9_s1", "wgcsl_reach_0.1-0.9_s1"]
        await pilot.press("enter", "escape")
        assert screen.query_one("#text", Input).value == ""
        screen.query_one("#task", Select).value = "push"
        await settle(pilot)
        assert table_keys(app) == []
        await pilot.press("escape")
        # sort by success, highest last; then reversed
        assert isinstance(screen, RunsScreen)
        screen.sort_key = "success"
        screen._resort()
        await pilot.pause()
        keys = table_keys(app)
        assert keys[-1] == "rbsl_reach_0.1-0.9_s0" and keys[-2] == "wgcsl_reach_0.1-0.9_s1"  # 0.85, then 0.84
        await pilot.press("O")
        assert table_keys(app)[0] == "rbsl_reach_0.1-0.9_s0"
        await pilot.press("o")  # next column: cost
        assert screen.sort_key == "cost"
        assert table_keys(app)[0] == "rbsl_reach_0.1-0.9_s1"  # the lowest cost return, 3.0


async def test_sort_arrow_and_info_line_follow_the_keys(tmp_path: Path) -> None:
    for algo in ("gcsl", "rbsl", "wgcsl"):  # ids start with the algorithm: sorting by algo keeps the order
        make_run(tmp_path, algo, 0)
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        table = app.screen.query_one("#runs", DataTable)
        info = app.screen.query_one("#info", Static)

        def header() -> str:
            return table.render_line(0).text

        assert "id ▲" in header() and "algo ▲" not in header()
        assert str(info.render()).startswith(str(tmp_path / "gcsl_reach_0.1-0.9_s0"))
        await pilot.press("down")  # the info line names the newly highlighted run
        assert str(info.render()).startswith(str(tmp_path / "rbsl_reach_0.1-0.9_s0"))
        order = table_keys(app)
        await pilot.press("o")  # by algo: the same order, a new arrow, not cropped by the narrow column
        await pilot.pause()
        assert table_keys(app) == order
        assert "algo ▲" in header() and "id ▲" not in header()
        await pilot.press("O")
        await pilot.pause()
        assert "algo ▼" in header() and table_keys(app) == order[::-1]
        assert str(info.render()).startswith(str(tmp_path / "rbsl_reach_0.1-0.9_s0"))  # the cursor kept its run


async def test_bad_form_input_gives_inline_messages_and_launches_nothing(tmp_path: Path) -> None:
    app = RbslApp(tmp_path / "runs", refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("n")
        await settle(pilot)
        assert isinstance(app.screen, NewRunScreen)
        await fill_form(pilot, algos="rbsl,nope", tasks="mars", mixes="0.7-0.7", seeds="1,x", sets="hidden=0 bogus=1")
        assert error_of(app, "algos") == "unknown algorithm 'nope'; valid: gcsl, wgcsl, gofar, amlag, rbsl"
        assert error_of(app, "tasks").startswith("unknown task 'mars'")
        assert "0.7-0.7" in error_of(app, "mixes")
        assert error_of(app, "seeds") == "--seeds expects comma-separated whole numbers, got '1,x'"
        assert error_of(app, "sets").startswith("--set 'bogus=1': expected FIELD=VALUE with a config field")
        await fill_form(pilot, sets="hidden=0")
        assert error_of(app, "sets") == "--set 'hidden=0': hidden must be a whole number from 1 to 1,024, got 0"
        app.screen.query_one("#limit", Input).value = "0"
        await pilot.press("ctrl+l")
        await settle(pilot)
        assert error_of(app, "limit") == "expected a number >= 1, got '0'"
        assert isinstance(app.screen, NewRunScreen)  # still on the form
        assert app.launcher.jobs == []
        assert not (tmp_path / "runs").exists()
        # fixing every field clears every message
        await fill_form(pilot, algos="gcsl", tasks="reach", mixes="0.5-0.5", seeds="0", sets="", preset="smoke")
        app.screen.query_one("#limit", Input).value = "1"
        await settle(pilot)
        assert all(error_of(app, n) == "" for n in ("algos", "tasks", "mixes", "seeds", "sets", "limit", "plan"))
        assert "1 run: 1 new" in str(app.screen.query_one("#preview", Static).render())


async def test_launch_a_smoke_grid_from_the_form_and_see_it_done(tmp_path: Path) -> None:
    root = tmp_path / "runs"
    make_run(root, "gcsl", 1, mix="0.5-0.5")  # finished already: skipped, not rerun
    app = RbslApp(root, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("n")
        await settle(pilot)
        await fill_form(pilot, algos="gcsl", tasks="reach", mixes="0.5-0.5", seeds="0,1", preset="smoke")
        preview = str(app.screen.query_one("#preview", Static).render())
        assert "2 runs: 1 new, 1 finished (skipped)" in preview
        await pilot.press("ctrl+l")
        await settle(pilot)
        assert isinstance(app.screen, RunsScreen)
        assert [j.run_dir.name for j in app.launcher.jobs] == ["gcsl_reach_0.5-0.5_s0"]
        await wait_until(pilot, lambda: states(app).get("gcsl_reach_0.5-0.5_s0") == "running")
        await wait_until(pilot, lambda: states(app).get("gcsl_reach_0.5-0.5_s0") == "done")
        run_dir = root / "gcsl_reach_0.5-0.5_s0"
        assert read_state(run_dir).state == "done"
        assert json.loads((run_dir / "summary.json").read_text())["seed"] == 0
        log = (root / ".rbsl-tui" / "logs" / "gcsl_reach_0.5-0.5_s0.log").read_text()
        assert log.startswith("$ rbsl-lab train --algo gcsl --task reach --mix 0.5-0.5 --seed 0 --preset smoke")
        assert f"run directory: {run_dir}" in log
        await pilot.pause(0.3)
        row = next(r for r in app.rows if r.key == "gcsl_reach_0.5-0.5_s0")
        assert (row.progress, row.eval_label) == (1.0, "final")
        # a grid that only names finished runs launches nothing
        await pilot.press("n")
        await settle(pilot)
        await fill_form(pilot, algos="gcsl", tasks="reach", mixes="0.5-0.5", seeds="0,1", preset="smoke")
        assert "2 runs: 2 finished (skipped)" in str(app.screen.query_one("#preview", Static).render())


async def test_cancel_a_running_run_from_the_table(tmp_path: Path) -> None:
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("n")
        await settle(pilot)
        await fill_form(pilot, algos="gcsl", mixes="0.5-0.5", preset="smoke", sets="cycles=100000 eval_every=50")
        await pilot.press("ctrl+l")
        await settle(pilot)
        key = "gcsl_reach_0.5-0.5_s0"
        await wait_until(pilot, lambda: read_state(tmp_path / key).cycle > 10 if (tmp_path / key).exists() else False)
        await wait_until(pilot, lambda: any(r.key == key and r.state == "running" and not r.starting for r in app.rows))
        for keep in ("enter", "n"):  # asks first: enter (on "keep") or n keeps the run going
            await pilot.press("c")
            await wait_until(pilot, lambda: isinstance(app.screen, ConfirmCancelScreen), timeout=120)
            await pilot.press(keep)
            await pilot.pause(0.3)
            assert isinstance(app.screen, RunsScreen) and states(app).get(key) == "running"
            assert read_state(tmp_path / key).state == "running"
        await pilot.press("c")
        await wait_until(pilot, lambda: isinstance(app.screen, ConfirmCancelScreen), timeout=120)
        await pilot.press("y")
        await wait_until(pilot, lambda: states(app).get(key) == "cancelled", timeout=120)
        job = app.launcher.jobs[0]
        assert job.proc is not None and job.proc.wait(timeout=120) == 143
        st = read_state(tmp_path / key)
        assert (st.state, st.error) == ("cancelled", "cancelled (SIGTERM)")
        assert "cancelled (SIGTERM); the run can be resumed" in job.log.read_text()


async def test_resume_an_interrupted_run(tmp_path: Path, one_torch_thread: None) -> None:
    cfg = resolve_config("wgcsl", "reach", "0.5-0.5", preset="smoke")
    with pytest.raises(KeyboardInterrupt):
        train(cfg, tmp_path / "w", stop_after=4)
    assert read_state(tmp_path / "w").state == "interrupted"
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        assert states(app) == {"w": "interrupted"}
        await pilot.press("r")
        await wait_until(pilot, lambda: states(app)["w"] == "done")
        assert app.launcher.jobs[0].argv[:3] == ["train", "--resume", str(tmp_path / "w")]
        assert read_state(tmp_path / "w").record["command"] == "resume"
        await pilot.press("r")  # a finished run is not resumed again
        assert len(app.launcher.jobs) == 1


async def test_queue_respects_the_limit_and_a_queued_run_can_be_dropped(tmp_path: Path) -> None:
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=1)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("n")
        await settle(pilot)
        await fill_form(pilot, algos="gcsl", mixes="0.5-0.5", seeds="0,1,2", preset="smoke", sets="cycles=100000")
        app.screen.query_one("#limit", Input).value = "1"
        await pilot.press("ctrl+l")
        await settle(pilot)
        await wait_until(pilot, lambda: len(app.launcher.active()) == 1)
        await pilot.pause(0.3)
        assert sorted(states(app).values()) == ["queued", "queued", "running"]
        assert len(app.launcher.active()) == 1
        table = app.screen.query_one("#runs", DataTable)
        queued = next(r.key for r in app.rows if r.state == "queued")
        table.move_cursor(row=table_keys(app).index(queued))
        await pilot.press("c")
        await wait_until(pilot, lambda: isinstance(app.screen, ConfirmCancelScreen), timeout=120)
        assert "off the queue" in str(app.screen.query_one(".question", Static).render())
        await pilot.press("y")
        await pilot.pause(0.3)
        assert queued not in states(app)
        for job in app.launcher.active():
            assert job.proc is not None
            job.proc.terminate()
            job.proc.wait(timeout=120)
        app.launcher.jobs.clear()


async def test_a_launch_that_cannot_start_shows_failed_and_the_app_goes_on(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    root = tmp_path / "file" / "runs"  # removed or unwritable after the app started: nothing can be made there
    app = RbslApp(root, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        app.launcher.submit(root / "a", ["train", "--algo", "gcsl", "--out", str(root / "a")], "train")
        app.refresh_runs()
        await wait_until(pilot, lambda: states(app).get("a") == "failed", timeout=120)
        (row,) = app.rows
        assert row.error == f"cannot start the run: {root}/.rbsl-tui/logs: Not a directory"
        assert any("cannot start the run" in str(n.message) for n in app._notifications)
        await pilot.press("down")  # the app goes on
        assert app.return_code is None and isinstance(app.screen, RunsScreen)


async def test_summary_shows_finished_runs_and_exports(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    bad = make_run(tmp_path, "gcsl", 5)
    (bad / "summary.json").write_text('{"final": ')  # left out of the table, and named
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("s")
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, SummaryScreen)
        table = screen.query_one("#table", DataTable)
        (bad / "summary.json").rename(bad / "summary.bad")
        cells = aggregate(collect(tmp_path))  # the library's own numbers, without the broken run
        (bad / "summary.bad").rename(bad / "summary.json")
        assert table.row_count == len(cells) == 2
        rows = [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]
        by_algo = {r[1]: r for r in rows}  # 120 columns: the narrow layout (task and mixture in one column)
        rb = next(c for c in cells if c.algo == "rbsl")
        assert by_algo["RbSL"][2] == "smoke"  # the config column
        assert by_algo["RbSL"][4].startswith(f"{rb.success_mean:.3f}±{rb.success_std:.3f}")
        assert by_algo["RbSL"][5] == f"{rb.cost_mean:.2f}±{rb.cost_std:.2f} ▼"  # the lowest cost
        wg = next(c for c in cells if c.algo == "wgcsl")
        best = "RbSL" if rb.success_mean > wg.success_mean else "WGCSL"
        assert [name for name, r in by_algo.items() if r[4].endswith("▲")] == [best]  # the best success
        assert by_algo["RbSL"][6].startswith("1.000/")  # the paper's ReachObstacle 0.1-0.9
        assert "final evaluation" in str(screen.query_one("#which", Static).render())
        legend = str(screen.query_one("#legend", Static).render())
        assert f"left out, unreadable: {bad / 'summary.json'}: unreadable (JSONDecodeError)" in legend
        await pilot.press("m", "x")
        assert (tmp_path / "table_final.md").read_text() == to_markdown(summary_rows(tmp_path), "final")
        exported = list(csv.DictReader(io.StringIO((tmp_path / "table_final.csv").read_text())))
        assert [r["algo"] for r in exported] == ["wgcsl", "rbsl"]  # Table I's order
        assert [float(r["success_mean"]) for r in exported] == pytest.approx([wg.success_mean, rb.success_mean])
        assert (tmp_path / "table_final.csv").read_text() == to_csv(summary_rows(tmp_path), "final")
        await pilot.press("b")
        await settle(pilot)
        assert "best periodic evaluation" in str(screen.query_one("#which", Static).render())
        (bad / "summary.json").unlink()
        best_cells = aggregate(collect(tmp_path), "best")
        rows = [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]
        assert rows[0][4].startswith(f"{best_cells[0].success_mean:.3f}")


async def test_detail_curves_config_log_and_evaluate(
    tmp_path: Path, one_torch_thread: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = resolve_config("rbsl", "reach", "0.5-0.5", preset="smoke", eval_every=2)
    train(cfg, tmp_path / "r")
    progress: list[str] = []
    shown = DetailScreen.on_action_progress

    def spy(self: DetailScreen, message: ActionProgress) -> None:
        progress.append(message.line)
        shown(self, message)

    monkeypatch.setattr(DetailScreen, "on_action_progress", spy)
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        await pilot.press("enter")
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, DetailScreen)
        from rbsl_lab.results import learning_curve

        curve = learning_curve(tmp_path / "r")
        shares = screen.query_one("#shares", LineChart)
        costs = screen.query_one("#costs", LineChart)
        assert [s.name for s in shares.series] == ["success", "progress", "pi_r share"]
        assert costs.series[0].xs == tuple(float(p["cycle"]) for p in curve)
        assert costs.series[0].ys == tuple(p["eval/cost_return"] for p in curve)
        assert costs.hlines[0].y == cfg.cost_limit
        assert screen.query_one("#evals", DataTable).row_count == len(curve) == 3
        await pilot.press("2")
        cfg_table = screen.query_one("#cfg", DataTable)
        values = {str(cfg_table.get_row_at(i)[0]): str(cfg_table.get_row_at(i)[2]) for i in range(cfg_table.row_count)}
        assert values["eval_every"] == "--set" and values["hidden"] == ""
        await pilot.press("3")
        assert "metrics.jsonl" in str(screen.query_one("#logtext", Static).render())
        # evaluate with another limit: a bad limit is refused inline, then it runs
        await pilot.press("e")
        await wait_until(pilot, lambda: isinstance(app.screen, EvalScreen), timeout=120)
        app.screen.query_one("#episodes", Input).value = "2"
        app.screen.query_one("#limit", Input).value = "-1"
        await pilot.click("#go")
        await wait_until(pilot, lambda: bool(str(app.screen.query_one("#limit-error", Label).render())), timeout=120)
        assert str(app.screen.query_one("#limit-error", Label).render()) == (
            "the cost limit l must be in [0, 50] violations per episode, got -1.0"
        )
        app.screen.query_one("#limit", Input).value = "0.5"
        go = app.screen.query_one("#go", Button)  # a button ignores clicks while it shows the last one
        await wait_until(pilot, lambda: not go.has_class("-active"), timeout=120)
        await pilot.click("#go")
        await wait_until(pilot, lambda: app.screen is screen, timeout=120)  # the dialog closes (slow under load)
        # a process of its own that imports torch and the tasks, then rolls out: minutes on a loaded machine
        results = screen.query_one("#results", Static)
        await wait_until(pilot, lambda: "final (cycle 6)" in str(results.render()), timeout=600)
        assert "eval 2 ep, l=0.5:" in str(screen.query_one("#results", Static).render())
        assert "limit l = 0.5 per episode = Q_C 0.262 (absorbing)" in str(screen.query_one("#results", Static).render())
        assert (tmp_path / "r" / "evals" / "eval_final_2_limit0.5.npz").exists()
        # its progress was shown as it went, and its result is kept on disk and listed on the Evals tab
        assert "eval 2 ep, l=0.5: final checkpoint (1 of 2), 0/2 episodes" in progress[0]
        assert any("best checkpoint (2 of 2), 2/2 episodes" in line for line in progress)
        (kept,) = (tmp_path / "r" / "evals" / "history").glob("*.json")
        record = json.loads(kept.read_text())
        assert (record["episodes"], record["limit_asked"], record["final"]["cycle"]) == (2, 0.5, 6)
        await pilot.press("4")
        hist = screen.query_one("#hist", DataTable)
        await wait_until(pilot, lambda: hist.row_count == 2, timeout=120)
        assert [str(c) for c in hist.get_row_at(0)[1:4]] == ["eval 2 ep, l=0.5", "final", "6"]
        assert "1 evaluation kept in" in str(screen.query_one("#histnote", Static).render())
        await pilot.press("1")
        # render: the path, or the command's error line in a build without 'rbsl-lab render'
        await pilot.press("v")
        await wait_until(pilot, lambda: "render" in str(screen.query_one("#results", Static).render()).split("\n")[-1])
        await settle(pilot)
        last = str(screen.query_one("#results", Static).render()).splitlines()[-1]
        from rbsl_lab.cli import build_parser

        commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
        has_render = "render" in commands.choices
        if has_render:
            assert last.startswith("3-D rollout written:") and (tmp_path / "r" / "renders" / "final.html").exists()
        else:
            assert last.startswith("render: rbsl-lab: error: argument command: invalid choice: 'render'")


def footer_keys(app: RbslApp) -> list[str]:
    return [str(getattr(key, "description", "")) for key in app.screen.query("FooterKey")]  # Textual's own type


async def test_one_run_screen_shows_each_run_opened_and_nothing_of_the_last(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        detail = app.detail_screen()
        await wait_until(pilot, lambda: detail.is_running, timeout=120)  # built before the first open
        table = app.screen.query_one("#runs", DataTable)
        runs_keys = footer_keys(app)
        assert runs_keys[:5] == ["New", "Cancel", "Resume", "Summary", "Data"]

        async def open_run(key: str) -> DetailScreen:
            table.move_cursor(row=table_keys(app).index(key))
            await pilot.press("enter")
            await settle(pilot)
            assert app.screen is detail and [type(s) for s in app.screen_stack[1:]] == [RunsScreen, DetailScreen]
            return detail

        def shown(screen: DetailScreen) -> tuple[str, dict[str, str], tuple[float, ...], list[str], str]:
            cfg = screen.query_one("#cfg", DataTable)
            config = {str(cfg.get_row_at(i)[0]): str(cfg.get_row_at(i)[1]) for i in range(cfg.row_count)}
            shares = screen.query_one("#shares", LineChart)
            return (
                str(screen.query_one("#runhead", Static).render()).split()[0], config,
                screen.query_one("#costs", LineChart).series[0].ys, [s.name for s in shares.series],
                str(screen.query_one("#results", Static).render()),
            )  # fmt: skip

        from rbsl_lab.results import learning_curve

        def costs(key: str) -> tuple[float, ...]:
            return tuple(p["eval/cost_return"] for p in learning_curve(tmp_path / key))

        screen = await open_run("rbsl_reach_0.1-0.9_s0")
        assert footer_keys(app)[:5] == ["Back", "Cancel", "Resume", "Eval", "3-D"]
        key, config, ys, names, results = shown(screen)
        assert (key, config["algo"], config["seed"]) == ("rbsl_reach_0.1-0.9_s0", '"rbsl"', "0")
        assert ys == costs("rbsl_reach_0.1-0.9_s0") == (8.0, 5.0, 3.5)
        assert names == ["success", "progress", "pi_r share"] and results == ""
        await pilot.press("3")  # the log tab in front, then back to the table
        assert screen.query_one(TabbedContent).active == "log"
        await pilot.press("escape")
        await settle(pilot)
        assert isinstance(app.screen, RunsScreen) and footer_keys(app) == runs_keys

        screen = await open_run("wgcsl_reach_0.1-0.9_s1")  # the same screen, showing the other run only
        assert screen.query_one(TabbedContent).active == "curves"
        key, config, ys, names, results = shown(screen)
        assert (key, config["algo"], config["seed"]) == ("wgcsl_reach_0.1-0.9_s1", '"wgcsl"', "1")
        assert ys == costs("wgcsl_reach_0.1-0.9_s1") == (11.0, 10.0, 10.6)
        assert names == ["success", "progress"]
        assert "wgcsl_reach_0.1-0.9_s1/metrics.jsonl" in str(screen.query_one("#logtext", Static).render())
        # a read of another run that lands late (the worker of the run shown before) is dropped
        screen.post_message(load_run(tmp_path, tmp_path / "rbsl_reach_0.1-0.9_s1"))
        await settle(pilot)
        assert shown(screen)[:3] == (key, config, ys)
        await pilot.press("backspace")  # backspace closes it too (no ESC wait)
        await settle(pilot)
        assert isinstance(app.screen, RunsScreen)

        screen = await open_run("broken_run")
        assert "not a valid run config" in shown(screen)[4]
        assert screen.query_one("#evals", DataTable).row_count == 0 and shown(screen)[2] == ()
        await pilot.press("escape")
        screen = await open_run("rbsl_reach_0.1-0.9_s1")
        key, config, ys, names, results = shown(screen)
        assert (key, ys, results) == ("rbsl_reach_0.1-0.9_s1", costs("rbsl_reach_0.1-0.9_s1"), "")
        # opening a run while the run screen is shown (the palette's "Open run") shows it there
        app.open_run(tmp_path / "gofar_reach_0.1-0.9_s0")
        await settle(pilot)
        assert app.screen_stack[-1] is screen and len(app.screen_stack) == 3
        assert shown(screen)[0] == "gofar_reach_0.1-0.9_s0"
        await pilot.press("escape")
        assert isinstance(app.screen, RunsScreen)


async def test_the_reused_run_screen_takes_a_theme_changed_while_it_was_hidden(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        detail = app.detail_screen()
        await wait_until(pilot, lambda: detail.is_running, timeout=120)  # built, off the stack
        table = app.screen.query_one("#runs", DataTable)

        async def open_first() -> None:
            table.move_cursor(row=0)
            await pilot.press("enter")
            await settle(pilot)
            assert app.screen is detail

        await open_first()
        dark = detail.query_one("#evals", DataTable).styles.background
        await pilot.press("escape")
        await settle(pilot)
        app.theme = "textual-light"
        await settle(pilot)
        runs_bg = app.screen.query_one("#runs", DataTable).styles.background
        await open_first()
        light = detail.query_one("#evals", DataTable).styles.background
        assert light != dark and light == runs_bg
        await pilot.press("escape")
        await settle(pilot)
        await open_first()  # no theme change since: the restyle is skipped, the styles stay
        assert detail.query_one("#evals", DataTable).styles.background == light


async def test_the_reused_run_screen_follows_the_run_it_shows_as_it_trains(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        table = app.screen.query_one("#runs", DataTable)
        for key in ("rbsl_reach_0.1-0.9_s0", "gofar_reach_0.1-0.9_s0"):  # the second on the screen the first left
            await pilot.press("escape")
            table.move_cursor(row=table_keys(app).index(key))
            await pilot.press("enter")
            await settle(pilot)
        screen = app.screen
        assert isinstance(screen, DetailScreen)
        evals = screen.query_one("#evals", DataTable)
        assert evals.row_count == 2
        line = {"kind": "eval", "cycle": 6, "updates": 24, **eval_metrics(0.9, 2.5)}
        with (tmp_path / "gofar_reach_0.1-0.9_s0" / "metrics.jsonl").open("a") as f:
            f.write(json.dumps(line) + "\n")
        await wait_until(pilot, lambda: evals.row_count == 3, timeout=120)
        assert [str(c) for c in evals.get_row_at(2)][:4] == ["eval", "6", "24", "0.900"]
        assert screen.query_one("#costs", LineChart).series[0].ys[-1] == 2.5
        await wait_until(pilot, lambda: "cycle      6 eval" in str(screen.query_one("#logtext", Static).render()))


async def test_footer_follows_the_keys_of_the_focused_widget(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        # the focused table takes enter (its own key, not shown); with nothing focused, enter opens
        assert footer_keys(app)[:5] == ["New", "Cancel", "Resume", "Summary", "Data"]
        app.screen.set_focus(None)
        await settle(pilot)
        assert footer_keys(app)[:6] == ["New", "Open", "Cancel", "Resume", "Summary", "Data"]
        await pilot.press("slash")  # the filter input takes the letters and enter: only app keys left
        await settle(pilot)
        assert footer_keys(app)[:2] == ["Quit", "Help"]
        await pilot.press("escape")  # clears the filters and focuses the table again
        await settle(pilot)
        assert footer_keys(app)[:5] == ["New", "Cancel", "Resume", "Summary", "Data"]


async def test_the_app_process_freezes_the_collector_after_the_warm_up(tmp_path: Path) -> None:
    assert gc.get_freeze_count() == 0
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2, freeze_gc=True)
    try:
        async with app.run_test(size=SIZE) as pilot:
            await wait_until(pilot, lambda: gc.get_freeze_count() > 0, timeout=300)
            assert "rbsl_lab.sweep" in sys.modules  # frozen once the warm-up imported the library
    finally:
        gc.unfreeze()


async def test_quit_offers_to_stop_only_the_apps_own_runs(tmp_path: Path) -> None:
    sleepers = [subprocess.Popen(["sleep", "60"], start_new_session=True) for _ in range(2)]
    never = tmp_path / "never-python"  # the app's own run: starts, never claims its directory
    never.write_text("#!/bin/sh\nexec sleep 60\n")
    never.chmod(0o755)
    root = tmp_path / "runs"
    try:
        for i, s in enumerate(sleepers):  # runs another terminal started
            make_run(root, "gcsl", i, "running", pid=s.pid, pid_start=process_start_time(s.pid))
        app = RbslApp(root, refresh_interval=0.1, limit=4)
        async with app.run_test(size=SIZE) as pilot:
            await settle(pilot)
            assert sorted(states(app).values()) == ["running", "running"]
            await pilot.press("ctrl+q")  # none of its own: it quits at once, offering nothing
            await wait_until(pilot, lambda: app.return_code is not None, timeout=120)
        assert app.return_code == 0
        assert all(s.poll() is None for s in sleepers)  # left alone
        app = RbslApp(root, refresh_interval=0.1, limit=4)
        app.CLAIM_WAIT = 0.5
        app.launcher.python = str(never)
        async with app.run_test(size=SIZE) as pilot:
            await settle(pilot)
            job = app.launcher.submit(root / "mine", ["train"], "train")
            app.refresh_runs()
            await wait_until(pilot, lambda: job.state == "active")
            await pilot.press("ctrl+q")
            await wait_until(pilot, lambda: isinstance(app.screen, QuitScreen), timeout=120)
            question = str(app.screen.query_one(".question", Static).render())
            assert "Quit with 1 run this app started running?" in question
            assert "2 more runs under the root, started elsewhere" in question
            await pilot.press("escape")
            assert isinstance(app.screen, RunsScreen)
            await pilot.press("ctrl+q")
            await wait_until(pilot, lambda: isinstance(app.screen, QuitScreen), timeout=120)
            await pilot.press("s")
            await wait_until(pilot, lambda: app.return_code is not None, timeout=300)
        assert job.proc is not None and job.proc.wait(timeout=120) == -15  # its own: stopped
        assert all(s.poll() is None for s in sleepers)  # the others' still run
    finally:
        for s in sleepers:
            s.kill()
            s.wait()


async def test_stop_on_quit_waits_for_a_starting_run_so_it_ends_cancelled(tmp_path: Path) -> None:
    slow = tmp_path / "slow-python"  # a run that takes 1.5 s to start importing (as under load)
    slow.write_text(f'#!/bin/sh\nsleep 1.5\nexec "{sys.executable}" "$@"\n')
    slow.chmod(0o755)
    root = tmp_path / "runs"
    app = RbslApp(root, refresh_interval=0.1, limit=2)
    app.CLAIM_WAIT = 600  # the run must take its directory first, however loaded the machine
    app.launcher.python = str(slow)
    run_dir = root / "gcsl_reach_0.5-0.5_s0"
    argv = ["train", "--algo", "gcsl", "--task", "reach", "--mix", "0.5-0.5", "--seed", "0", "--preset", "smoke"]
    async with app.run_test(size=SIZE) as pilot:
        await settle(pilot)
        app.launcher.submit(run_dir, [*argv, "--set", "cycles=100000", "--out", str(run_dir)], "train")
        app.launcher.submit(root / "queued", [*argv, "--out", str(root / "queued")], "train")
        app.launcher.limit = 1
        app.refresh_runs()
        await wait_until(pilot, lambda: len(app.launcher.active()) == 1)
        await wait_until(pilot, lambda: states(app).get("gcsl_reach_0.5-0.5_s0") == "running")
        assert not (run_dir / "status.json").exists()  # still starting: nothing on disk yet
        assert [r.starting for r in app.rows if r.path == run_dir] == [True]
        await pilot.press("ctrl+q")
        await wait_until(pilot, lambda: isinstance(app.screen, QuitScreen), timeout=120)
        await pilot.press("s")
        await wait_until(pilot, lambda: app.return_code is not None, timeout=900)
    job = app.launcher.jobs[0]
    assert job.proc is not None and job.proc.wait(timeout=300) == 143  # it took the directory, then SIGTERM
    st = read_state(run_dir)
    assert (st.state, st.error) == ("cancelled", "cancelled (SIGTERM)")
    assert (run_dir / "config.json").exists()  # resumable
    assert [j.run_dir for j in app.launcher.jobs] == [run_dir]  # the queued one was dropped, never started
    assert not (root / "queued").exists()


async def test_a_run_that_never_takes_its_directory_is_stopped_after_the_wait(tmp_path: Path) -> None:
    never = tmp_path / "never-python"  # starts, never claims a run directory
    never.write_text("#!/bin/sh\nexec sleep 60\n")
    never.chmod(0o755)
    launcher = Launcher(tmp_path, 2)
    launcher.python = str(never)
    jobs = [launcher.submit(tmp_path / name, ["train"], "train") for name in ("a", "b")]
    assert launcher.pump() == jobs
    t0 = time.monotonic()
    assert launcher.stop_when_owned(jobs[:1], timeout=0.5) == jobs[:1]
    assert time.monotonic() - t0 >= 0.5
    give_up = threading.Event()
    give_up.set()  # ctrl+q a second time: no waiting
    assert launcher.stop_when_owned(jobs[1:], timeout=60, give_up=give_up) == jobs[1:]
    assert [j.proc.wait(timeout=10) for j in jobs if j.proc is not None] == [-15, -15]


async def test_datasets_screen_lists_cards(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    shipped = make_datasets(tmp_path / "shipped")
    local = make_datasets(tmp_path / "mine")
    monkeypatch.setenv("RBSL_LAB_DATASETS", str(shipped))
    monkeypatch.chdir(tmp_path)
    app = RbslApp(tmp_path / "runs", refresh_interval=0.1, limit=2, data_dir=local)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("d")
        await settle(pilot)
        screen = app.screen
        assert isinstance(screen, DatasetsScreen)
        table = screen.query_one(DataTable)
        rows = [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]
        assert [(r[0], r[1]) for r in rows] == [
            ("shipped", "orphan.npz"), ("shipped", "reach_expert.npz"), ("shipped", "reach_random.npz"),
            ("local", "orphan.npz"), ("local", "reach_expert.npz"), ("local", "reach_random.npz"),
        ]  # fmt: skip
        # at 120 columns: source, file, policy, episodes, success, cost
        assert rows[0][2] == "its card orphan.json is missing"
        assert rows[1][2:6] == ["expert", "500", "0.984", "2.83"]
        table.move_cursor(row=1)
        await pilot.pause()
        card = str(screen.query_one("#card", Static).render())
        assert card.startswith(str(shipped / "reach_expert.npz")) and "success_rate: 0.984" in card


async def test_help_and_palette_cover_every_action(tmp_path: Path) -> None:
    app = RbslApp(tmp_path, refresh_interval=0.1, limit=2)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("f1")
        assert isinstance(app.screen, HelpScreen)
        await pilot.press("escape")
        titles = {c.title for c in app.get_system_commands(app.screen)}
        wanted = ["New run or grid", "Cancel run", "Resume run", "Evaluate run", "Render 3-D rollout"]
        wanted += ["Summary (Table I)", "Datasets", "Export Markdown", "Export CSV", "Filter runs", "Help"]
        assert set(wanted) <= titles
        # every palette entry reaches an action of some screen (or says it is not available here)
        screens = [RunsScreen, DetailScreen, SummaryScreen, NewRunScreen]
        names = {"new_run", "open_run", "cancel_run", "resume_run", "evaluate", "render", "summary", "datasets",
                 "toggle_which", "export_markdown", "export_csv", "focus_filter", "sort_next", "refresh"}  # fmt: skip
        assert all(any(hasattr(s, f"action_{n}") for s in screens) for n in names)
        await pilot.press("ctrl+p")
        await pilot.pause()
        await pilot.press(*"summary", "enter")
        await settle(pilot)
        assert isinstance(app.screen, SummaryScreen)
