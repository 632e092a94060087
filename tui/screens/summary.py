"""The summary screen: Table I's layout over the finished runs, exportable as Markdown and CSV."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.events import Resize
from textual.message import Message
from textual.screen import Screen
from textual.widgets import DataTable, Header, Static

from rbsl_lab.paths import atomic_write_bytes

from ..model import RunRow
from ..summary_table import HEADERS, SummaryRow, finished_runs, summary_rows, title, to_csv, to_markdown
from ..widgets.footer import KeysFooter
from ..widgets.table import Table

#: Narrow terminals: task and mixture in one column, the variant as a mark, no pi_r share.
NARROW: tuple[str, ...] = ("task, mix", "algo", "seeds", "success", "cost return", "paper s.", "paper c.")
WIDE_AT = 110

if TYPE_CHECKING:
    from ..app import RbslApp


class SummaryLoaded(Message):
    """The table's rows, read in a worker."""

    def __init__(self, rows: list[SummaryRow], which: str, error: str | None = None) -> None:
        super().__init__()
        self.rows, self.which, self.error = rows, which, error


class SummaryScreen(Screen[None]):
    """Finished runs grouped by task, mixture, algorithm and variant; mean ± std over seeds."""

    CSS_PATH = "summary.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "app.pop_screen", "Back"),
        Binding("b", "toggle_which", "Final/best"),
        Binding("m", "export_markdown", "Export .md"),
        Binding("x", "export_csv", "Export .csv"),
    ]

    def __init__(self) -> None:
        super().__init__()
        self.which = "final"
        self.table_rows: list[SummaryRow] = []
        self.narrow = False
        self._done_keys: tuple[str, ...] | None = None

    @property
    def rbsl(self) -> RbslApp:
        """The app, typed."""
        return self.app  # type: ignore[return-value]

    def compose(self) -> ComposeResult:
        """Which evaluation, the table, the legend."""
        yield Header()
        yield Static(id="which")
        yield Table(id="table", cursor_type="row", zebra_stripes=True)
        yield Static(id="legend")
        yield KeysFooter()

    def on_mount(self) -> None:
        """Columns for the width, then the first read."""
        self._set_columns(self.app.size.width)
        self.runs_updated(self.rbsl.rows)

    def _set_columns(self, width: int) -> None:
        self.narrow = width < WIDE_AT
        table = self.query_one(DataTable)
        if table.columns:
            table.clear(columns=True)
        for h in NARROW if self.narrow else HEADERS:
            table.add_column(h, key=h)
        if self.table_rows:
            self._fill()

    def on_resize(self, event: Resize) -> None:
        """Fewer, shorter columns on a narrow terminal (the paper's numbers stay in view)."""
        if (event.size.width < WIDE_AT) != self.narrow:
            self._set_columns(event.size.width)

    def runs_updated(self, rows: list[RunRow]) -> None:
        """Re-read when the set of finished runs changed."""
        keys = tuple(sorted(r.key for r in rows if r.state == "done"))
        if keys != self._done_keys:
            self._done_keys = keys
            self._read_table()

    @work(thread=True, exclusive=True, group="summary", exit_on_error=False)
    def _read_table(self) -> None:
        which = self.which
        problems = finished_runs(self.rbsl.root)[1]
        error = f"left out, unreadable: {'; '.join(problems)}" if problems else None
        self.post_message(SummaryLoaded(summary_rows(self.rbsl.root, which), which, error))

    def on_summary_loaded(self, message: SummaryLoaded) -> None:
        """Fill the table, marking the best success and the lowest cost of each block."""
        if message.which != self.which:
            return
        self.table_rows = message.rows
        self._fill()
        n_runs = len(self._done_keys or ())
        head = Text(title(self.which), style="bold").append(
            f"   {n_runs} finished run{'s' * (n_runs != 1)}, {len(message.rows)} cells", style="dim"
        )
        self.query_one("#which", Static).update(head)
        legend = Text("mean ± std over seeds · ")
        legend.append("▲ best success", style="bold green").append(" · ")
        legend.append("▼ lowest cost", style="bold cyan").append(" (per task and mixture) · ")
        legend.append("paper: its Table I" + (" · ·r: release variant" if self.narrow else ""), style="dim")
        if message.error:
            legend.append("\n" + message.error, style="red")
        if not message.rows:
            legend = Text("no finished run under the root yet (a run is finished when it has summary.json)")
        self.query_one("#legend", Static).update(legend)

    def _fill(self) -> None:
        table = self.query_one(DataTable)
        table.clear()
        last_block = None
        for r in self.table_rows:
            t = r.texts()
            block = (r.cell.task, r.cell.mix)
            first = block != last_block
            last_block = block
            success = Text(t[5] + (" ▲" if r.best_success else "  "), style="bold green" if r.best_success else "")
            cost = Text(t[6] + (" ▼" if r.lowest_cost else "  "), style="bold cyan" if r.lowest_cost else "")
            if self.narrow:
                algo = t[2] + ("·r" if r.cell.variant == "release" else "")
                paper_cost = f"{r.paper.cost:.3f}" if r.paper else "-"
                success.plain = success.plain.replace(" ± ", "±")
                cost.plain = cost.plain.replace(" ± ", "±")
                where = f"{r.cell.task} {r.cell.mix}" if first else ""
                table.add_row(where, algo, t[4], success, cost, Text(t[8], style="dim"), Text(paper_cost, style="dim"))
            else:
                cells = [t[0] if first else "", t[1] if first else "", t[2], t[3], t[4], success, cost, t[7]]
                table.add_row(*cells, Text(t[8], style="dim"), Text(t[9], style="dim"))

    def action_toggle_which(self) -> None:
        """Switch between the final and the best periodic evaluation."""
        self.which = "best" if self.which == "final" else "final"
        self._read_table()

    def _export(self, suffix: str, text: str) -> None:
        if not self.table_rows:
            self.notify("nothing to export: no finished run yet", severity="warning")
            return
        path = self.rbsl.root / f"table_{self.which}.{suffix}"
        atomic_write_bytes(path, text.encode())
        self.notify(f"written: {path}")

    def action_export_markdown(self) -> None:
        """Write ``<root>/table_<which>.md``."""
        self._export("md", to_markdown(self.table_rows, self.which))

    def action_export_csv(self) -> None:
        """Write ``<root>/table_<which>.csv``."""
        self._export("csv", to_csv(self.table_rows, self.which))
