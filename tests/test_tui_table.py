"""The app's Table: a header drawn before the columns are measured is redrawn after."""

from __future__ import annotations

from typing import Any

import pytest
from textual.app import App, ComposeResult
from textual.widgets import DataTable

from rbsl_lab.tui.widgets.table import Table

pytestmark = pytest.mark.asyncio


class OneTable(App[None]):
    def __init__(self, table: DataTable[Any]) -> None:
        super().__init__()
        self.table = table

    def compose(self) -> ComposeResult:
        yield self.table


async def header_after_late_measure(table: DataTable[Any]) -> str:
    """Add a row wider than its column's label, draw before the idle event measures it, then after."""
    table.styles.width = "1fr"  # a fixed width, as on the app's screens: measuring does not resize it
    table.styles.height = "1fr"
    app = OneTable(table)
    async with app.run_test(size=(60, 10)) as pilot:
        table.add_column("eval", key="eval")
        table.add_column("cycle", key="cycle")
        await pilot.pause()
        table.add_row("final", "6")
        table.render_line(0)  # a frame drawn before the idle event: the header at the label's width
        await pilot.pause()
        await pilot.pause()
        return table.render_line(0).text


async def test_the_header_follows_a_column_measured_after_a_frame() -> None:
    header = await header_after_late_measure(Table())
    # "final" is wider than "eval": the measured header pads "eval" to five cells
    assert header.startswith(" eval   cycle")


async def test_textual_datatable_keeps_the_frame_drawn_before_measuring() -> None:
    """Why Table exists; should a later Textual redraw the header itself, this says so and skips."""
    header = await header_after_late_measure(DataTable())
    if header.startswith(" eval   cycle"):
        pytest.skip("Textual's DataTable now redraws a header measured late: Table's cache drop is not needed")
    assert header.startswith(" eval  cycle")
