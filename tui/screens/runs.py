"""The runs screen: every run under the root in a live table; sort, filter, open, cancel, resume."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from rich.text import Text
from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal
from textual.events import Resize
from textual.screen import Screen
from textual.widgets import DataTable, Header, Input, Select, Static
from textual.widgets.data_table import ColumnKey

from ..model import SORT_KEYS, RunRow, filter_rows, format_elapsed
from ..widgets.footer import KeysFooter
from ..widgets.table import Table
from .compact import apply_compact

if TYPE_CHECKING:
    from ..app import RbslApp

STATE_STYLES: dict[str, str] = {
    "queued": "dim",
    "running": "bold yellow",
    "done": "green",
    "failed": "bold red",
    "cancelled": "magenta",
    "interrupted": "dark_orange",
    "unreadable": "reverse red",
}
#: column key -> header, in table order; the compact set fits 80 columns (the id names the rest).
COLUMNS: dict[str, str] = {
    "id": "id", "algo": "algo", "task": "task", "mix": "mix", "seed": "seed", "preset": "preset",
    "variant": "variant", "status": "status", "progress": "progress", "success": "success",
    "cost": "cost ret", "elapsed": "elapsed",
}  # fmt: skip
COMPACT: tuple[str, ...] = ("id", "status", "progress", "success", "cost", "elapsed")
MEDIUM: tuple[str, ...] = ("id", "algo", "task", "mix", "seed", "status", "progress", "success", "cost", "elapsed")
MEDIUM_AT, WIDE_AT = 100, 140


def columns_for(width: int) -> tuple[str, ...]:
    """The columns that fit ``width`` (the id names algorithm, task, mixture and seed of sweep runs)."""
    return tuple(COLUMNS) if width >= WIDE_AT else MEDIUM if width >= MEDIUM_AT else COMPACT


def progress_text(row: RunRow, width: int = 8) -> Text:
    """A bar and percentage (``starting`` while the process imports)."""
    if row.starting:
        return Text("starting…", style="yellow")
    if row.state in ("queued", "unreadable"):
        return Text("-", style="dim")
    done = round(row.progress * width)
    return Text("█" * done, style="green").append("░" * (width - done), style="dim").append(f" {row.progress:4.0%}")


def cells(row: RunRow, columns: tuple[str, ...]) -> list[Any]:
    """A row's cells for the given columns."""
    values: dict[str, Any] = {
        "id": row.key,
        "algo": row.algo,
        "task": row.task,
        "mix": row.mix,
        "seed": "?" if row.seed < 0 else str(row.seed),
        "preset": row.preset,
        "variant": row.variant,
        "status": Text(row.state, style=STATE_STYLES.get(row.state, "")),
        "progress": progress_text(row),
        "success": Text("-" if row.success is None else f"{row.success:.3f}", justify="right"),
        "cost": Text("-" if row.cost is None else f"{row.cost:.2f}", justify="right"),
        "elapsed": Text(format_elapsed(row.elapsed), justify="right"),
    }
    return [values[c] for c in columns]


class RunsScreen(Screen[None]):
    """Every run under the root: the app's home screen."""

    CSS_PATH = "runs.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("n", "new_run", "New"),
        Binding("enter", "open_run", "Open", show=True),
        Binding("c", "cancel_run", "Cancel"),
        Binding("r", "resume_run", "Resume"),
        Binding("s", "summary", "Summary"),
        Binding("d", "datasets", "Data"),
        Binding("slash", "focus_filter", "Filter", show=False),
        Binding("o", "sort_next", "Sort", show=False),
        Binding("O", "sort_reverse", "Reverse", show=False),
        Binding("escape", "clear_filter", "Clear filter", show=False),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.sort_key = "id"
        self.sort_reverse = False
        self.columns: tuple[str, ...] = tuple(COLUMNS)
        self._shown: list[RunRow] = []
        self._counts_line: tuple[str, int] | None = None
        self._cell_cache: dict[tuple[RunRow, tuple[str, ...]], list[Any]] = {}
        self._info_text: Text | None = None

    @property
    def rbsl(self) -> RbslApp:
        """The app, typed."""
        return self.app  # type: ignore[return-value]

    def compose(self) -> ComposeResult:
        """Filters, the table, a line about the highlighted run, the keys."""
        yield Header()
        with Horizontal(id="filters"):
            yield Input(placeholder="/ filter by words", id="text")
            yield Select([(t, t) for t in ("reach", "push", "pickandplace", "slide")], prompt="task", id="task")
            yield Select([(a, a) for a in ("gcsl", "wgcsl", "gofar", "amlag", "rbsl")], prompt="algo", id="algo")
            states = ("queued", "running", "done", "failed", "cancelled", "interrupted", "unreadable")
            yield Select([(s, s) for s in states], prompt="status", id="state")
        yield Table(id="runs", cursor_type="row", zebra_stripes=True)
        yield Static(id="info")
        yield Static(id="counts")
        yield KeysFooter()

    def on_mount(self) -> None:
        """Columns for the current width, then the rows the app has."""
        apply_compact(self, self.app.size.height)
        self._set_columns(self.app.size.width)
        table = self.query_one(DataTable)
        table.focus()
        # the info line follows the cursor in the same frame as the highlight (a RowHighlighted
        # handler would repaint it a frame later, after the message went through the queues)
        self.watch(table, "cursor_coordinate", self._update_info, init=False)
        self.runs_updated(self.rbsl.rows)

    def _set_columns(self, width: int) -> None:
        self.columns = columns_for(width)
        table = self.query_one(DataTable)
        if table.columns:
            table.clear(columns=True)
        for key in self.columns:
            table.add_column(self._header_label(key), key=key)
        self._shown = []

    def _header_label(self, key: str) -> Text:
        arrow = (" ▼" if self.sort_reverse else " ▲") if key == self.sort_key else ""
        return Text(COLUMNS[key] + arrow, style="bold" if arrow else "")

    def on_resize(self, event: Resize) -> None:
        """Switch between the full and the compact column set."""
        apply_compact(self, event.size.height)
        if columns_for(event.size.width) != self.columns:
            self._set_columns(event.size.width)
            self.runs_updated(self.rbsl.rows)

    def _filtered(self, rows: list[RunRow]) -> list[RunRow]:
        def value(select_id: str) -> str:
            v = self.query_one(f"#{select_id}", Select).value
            return v if isinstance(v, str) else ""

        text = self.query_one("#text", Input).value
        shown = filter_rows(rows, value("task"), value("algo"), value("state"), text)
        shown.sort(key=SORT_KEYS[self.sort_key], reverse=self.sort_reverse)
        return shown

    def runs_updated(self, rows: list[RunRow]) -> None:
        """Show ``rows`` (filtered and sorted), updating only the cells that changed."""
        table = self.query_one(DataTable)
        shown = self._filtered(rows)
        keys = [r.key for r in shown]
        if keys == [r.key for r in self._shown]:
            for old, new in zip(self._shown, shown, strict=True):
                if old != new:
                    for col, value in zip(self.columns, self._cells(new), strict=True):
                        table.update_cell(new.key, col, value, update_width=True)
        elif sorted(keys) == sorted(r.key for r in self._shown) and "id" in self.columns:
            # the same runs in another order (a new sort): move rows instead of rebuilding them
            position = {k: i for i, k in enumerate(keys)}
            current = self._current_key()
            table.sort("id", key=lambda key: position[str(key)])
            for old, new in zip(sorted(self._shown, key=lambda r: position[r.key]), shown, strict=True):
                if old != new:
                    for col, value in zip(self.columns, self._cells(new), strict=True):
                        table.update_cell(new.key, col, value, update_width=True)
            if current in position:
                table.move_cursor(row=position[current], animate=False)
        else:
            current = self._current_key()
            table.clear()
            for r in shown:
                table.add_row(*self._cells(r), key=r.key)
            if current in keys:
                table.move_cursor(row=keys.index(current), animate=False)
        self._shown = shown
        self._update_lines(rows)

    def _cells(self, row: RunRow) -> list[Any]:
        key = (row, self.columns)
        hit = self._cell_cache.get(key)
        if hit is None:
            if len(self._cell_cache) > 4 * len(self._shown) + 1000:
                self._cell_cache.clear()
            hit = self._cell_cache[key] = cells(row, self.columns)
        return hit

    def _current_key(self) -> str | None:
        table = self.query_one(DataTable)
        if not self._shown or table.cursor_row >= len(self._shown):
            return None
        return self._shown[table.cursor_row].key

    def current(self) -> RunRow | None:
        """The highlighted run."""
        table = self.query_one(DataTable)
        if not self._shown or not 0 <= table.cursor_row < len(self._shown):
            return None
        return self._shown[table.cursor_row]

    def _update_lines(self, rows: list[RunRow]) -> None:
        counts: dict[str, int] = {}
        for r in rows:
            counts[r.state] = counts.get(r.state, 0) + 1
        parts = [f"{n} {s}" for s, n in sorted(counts.items())]
        filt = f" ({len(self._shown)} shown)" if len(self._shown) != len(rows) else ""
        head = "no runs yet: press n to start one"
        if rows:
            head = f"{len(rows)} run{'s' * (len(rows) != 1)}{filt}: " + ", ".join(parts)
        line = (head, self.rbsl.launcher.limit)
        if line != self._counts_line:  # a changed height re-lays the screen out: only when it changes
            self._counts_line = line
            counts_text = Text(head, style="bold").append(f"  · {line[1]} at once", style="dim")
            self.query_one("#counts", Static).update(counts_text)
        self._update_info()

    def _update_info(self) -> None:
        """The line about the highlighted run; repainted only when it changes, never re-laid out."""
        row = self.current()
        text = Text()
        if row is not None:
            text = Text(str(row.path), style="dim")
            if row.error:
                text.append("  " + row.error, style=STATE_STYLES.get(row.state, "red"))
            elif row.eval_label != "-":
                text.append(f"  latest evaluation: {row.eval_label}")
            if row.note:
                text.append("  " + row.note, style="yellow")
        if text != self._info_text:
            self._info_text = text
            # one line of fixed height (runs.tcss): a new text never changes the layout
            self.query_one("#info", Static).update(text, layout=False)

    @on(DataTable.RowSelected)
    def _selected(self) -> None:
        self.action_open_run()

    @on(DataTable.HeaderSelected)
    def _header_clicked(self, event: DataTable.HeaderSelected) -> None:
        key = str(event.column_key.value)
        if key == self.sort_key:
            self.sort_reverse = not self.sort_reverse
        else:
            self.sort_key, self.sort_reverse = key, False
        self._resort()

    @on(Input.Changed, "#text")
    @on(Select.Changed)
    def _filters_changed(self) -> None:
        self.runs_updated(self.rbsl.rows)

    @on(Input.Submitted, "#text")
    def _filter_done(self) -> None:
        self.query_one(DataTable).focus()

    def _resort(self) -> None:
        table = self.query_one(DataTable)
        for key in self.columns:
            column = table.columns[ColumnKey(key)]
            column.label = self._header_label(key)
            # a column as narrow as its header would crop the arrow: widen it (it stays that wide)
            column.content_width = max(column.content_width, column.label.cell_len)
        table._require_update_dimensions = True  # the scroll width follows the widened column
        # the table caches rendered lines, header included; an unchanged row order (sorting by
        # algo keeps the id order) would otherwise leave the old arrow on screen
        table.notify_style_update()
        self.runs_updated(self.rbsl.rows)

    def action_sort_next(self) -> None:
        """Sort by the next column."""
        i = self.columns.index(self.sort_key) if self.sort_key in self.columns else -1
        self.sort_key, self.sort_reverse = self.columns[(i + 1) % len(self.columns)], False
        self._resort()

    def action_sort_reverse(self) -> None:
        """Reverse the sort order."""
        self.sort_reverse = not self.sort_reverse
        self._resort()

    def action_focus_filter(self) -> None:
        """Type a filter."""
        self.query_one("#text", Input).focus()

    def action_clear_filter(self) -> None:
        """Clear every filter and go back to the table."""
        self.query_one("#text", Input).value = ""
        for select in self.query(Select):
            select.clear()
        self.query_one(DataTable).focus()

    def action_new_run(self) -> None:
        """Open the new-run form."""
        from .new_run import NewRunScreen

        self.app.push_screen(NewRunScreen())

    def action_open_run(self) -> None:
        """Open the highlighted run."""
        row = self.current()
        if row is not None:
            self.rbsl.open_run(row.path)

    def action_cancel_run(self) -> None:
        """Cancel the highlighted run (after asking)."""
        row = self.current()
        if row is not None:
            self.rbsl.ask_cancel(row)

    def action_resume_run(self) -> None:
        """Resume the highlighted run."""
        row = self.current()
        if row is not None:
            self.rbsl.resume(row)

    def action_summary(self) -> None:
        """Table I over the finished runs."""
        from .summary import SummaryScreen

        self.app.push_screen(SummaryScreen(self.rbsl.cost_box))

    def action_datasets(self) -> None:
        """The datasets and their cards."""
        from .datasets import DatasetsScreen

        self.app.push_screen(DatasetsScreen())

    def action_refresh(self) -> None:
        """Rescan now."""
        self.rbsl.refresh_runs()
