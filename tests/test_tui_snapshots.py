"""SVG snapshots of the app's main screens at 120 x 40 (pytest-textual-snapshot).

The data are hand-written run directories with fixed numbers and times (``tui_fixtures``), under
a relative root, so the pictures do not depend on the machine, the clock or the shipped datasets.
Update them with ``pytest tests/test_tui_snapshots.py --snapshot-update`` and look at the diff.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from textual.widgets import Input, Label, Select
from tui_fixtures import make_datasets, make_gallery

from rbsl_lab.tui.app import RbslApp
from rbsl_lab.tui.widgets.table import Table

SIZE = (120, 40)
SnapCompare = Callable[..., bool]


@pytest.fixture()
def gallery(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> RbslApp:
    monkeypatch.chdir(tmp_path)
    make_gallery(Path("runs"))
    monkeypatch.setenv("RBSL_LAB_DATASETS", str(make_datasets(Path("shipped"))))
    return RbslApp(Path("runs"), refresh_interval=3600, limit=2)


async def settled(pilot: Pilot[Any]) -> None:
    """Wait for the start-up work (the warm-up import, the run screen), then for the workers.

    Textual's idle wait gives up after a second; the warm-up's torch import, landing
    between a key and the picture, once left a table drawn before its column widths were set.
    """
    app = pilot.app
    assert isinstance(app, RbslApp)
    for _ in range(600):
        if not app.starting_up:
            break
        await pilot.pause(0.05)
    assert not app.starting_up, "the app's start-up work did not finish in 30 s"
    for _ in range(3):
        await pilot.app.workers.wait_for_complete()
        await pilot.pause()
    # Then until the picture holds still: a worker's rows arrive as a message after the worker
    # is done, and a DataTable measures its columns on a later idle event.
    last, still = "", 0
    for _ in range(300):
        shot = app.export_screenshot()
        measured_all = not any(t.unmeasured for t in app.screen.query(Table))
        still = still + 1 if shot == last and measured_all else 0
        if still >= 3:
            return
        last = shot
        await pilot.pause(0.05)
    raise AssertionError("the screen did not settle in 300 looks")


def test_runs_screen(gallery: RbslApp, snap_compare: SnapCompare) -> None:
    assert snap_compare(gallery, terminal_size=SIZE, run_before=settled)


def test_run_detail_screen(gallery: RbslApp, snap_compare: SnapCompare) -> None:
    async def open_run(pilot: Pilot[Any]) -> None:
        await settled(pilot)
        await pilot.press("down", "down", "down", "down", "enter")  # rbsl_reach_0.1-0.9_s0
        await settled(pilot)

    assert snap_compare(gallery, terminal_size=SIZE, run_before=open_run)


def test_summary_screen(gallery: RbslApp, snap_compare: SnapCompare) -> None:
    async def summary(pilot: Pilot[Any]) -> None:
        await settled(pilot)
        await pilot.press("s")
        await settled(pilot)

    assert snap_compare(gallery, terminal_size=SIZE, run_before=summary)


def test_datasets_screen(gallery: RbslApp, snap_compare: SnapCompare) -> None:
    async def datasets(pilot: Pilot[Any]) -> None:
        await settled(pilot)
        await pilot.press("d")
        await settled(pilot)
        await pilot.press("down")

    assert snap_compare(gallery, terminal_size=SIZE, run_before=datasets)


def test_new_run_form(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, snap_compare: SnapCompare) -> None:
    monkeypatch.chdir(tmp_path)
    app = RbslApp(Path("runs"), refresh_interval=3600, limit=2)

    async def form(pilot: Pilot[Any]) -> None:
        await settled(pilot)
        await pilot.press("n")
        await settled(pilot)
        for field in app.screen.query(Input):
            field.cursor_blink = False  # a blinking cursor would make the picture depend on the time
        app.screen.query_one("#algos", Input).value = "rbsl,wgcsl"
        app.screen.query_one("#seeds", Input).value = "0,1,2"
        app.screen.query_one("#mixes", Input).value = "0.1-0.9,0.7-0.7"  # a mixture that does not sum to 1
        app.screen.query_one("#preset", Select).value = "smoke"
        await settled(pilot)
        # the check runs in a worker per change: under load, wait for the last one's message
        error = app.screen.query_one("#mixes-error", Label)
        for _ in range(600):
            if error.display:
                break
            await asyncio.sleep(0.05)
            await settled(pilot)
        assert error.display

    assert snap_compare(app, terminal_size=SIZE, run_before=form)
