"""The summary screen: Table I's layout over the finished runs, exportable as Markdown and CSV.

Cells group runs of one identity (their whole config but the seed: ``run_identity``), so the
screen never averages runs of two presets or overrides into one number; each row shows its
preset and a note number, the notes (the overrides) under the table. Costs are on one box at a
time (``c`` switches between the paper's and the release's; ``rbsl-lab tui --cost-box``).
"""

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
from ..summary_table import SummaryRow, finished_runs, headers, notes, summary_rows, title, to_csv, to_markdown
from ..widgets.footer import KeysFooter
from ..widgets.table import Table

#: Narrow terminals: task and mixture in one column, the variant as a mark, one box, no pi_r share.
NARROW: tuple[str, ...] = ("task, mix", "algo", "config", "n", "success", "cost", "paper s/c")
#: Short task names for the narrow layout.
SHORT_TASKS: dict[str, str] = {"pickandplace": "pick"}
WIDE_AT = 150

if TYPE_CHECKING:
    from ..app import RbslApp


class SummaryLoaded(Message):
    """The table's rows, read in a worker."""

    def __init__(self, rows: list[SummaryRow], which: str, error: str | None = None, box: str = "paper") -> None:
        super().__init__()
        self.rows, self.which, self.error, self.box = rows, which, error, box


class SummaryScreen(Screen[None]):
    """Finished runs grouped by identity (task, mixture, algorithm, variant, preset, overrides); mean ± std."""

    CSS_PATH = "summary.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "app.pop_screen", "Back"),
        Binding("b", "toggle_which", "Final/best"),
        Binding("c", "toggle_box", "Cost box"),
        Binding("m", "export_markdown", "Export .md"),
        Binding("x", "export_csv", "Export .csv"),
    ]

    def __init__(self, cost_box: str = "paper") -> None:
        super().__init__()
        self.which = "final"
        self.box = cost_box
        self._columns_box = cost_box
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
        self._columns_box = self.box
        table = self.query_one(DataTable)
        if table.columns:
            table.clear(columns=True)
        for h in NARROW if self.narrow else headers(self.box):
            table.add_column(f"cost ({self.box})" if h == "cost" else h, key=h)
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
        which, box = self.which, self.box
        problems = finished_runs(self.rbsl.root)[1]
        error = f"left out, unreadable: {'; '.join(problems)}" if problems else None
        self.post_message(SummaryLoaded(summary_rows(self.rbsl.root, which, box), which, error, box))

    def on_summary_loaded(self, message: SummaryLoaded) -> None:
        """Fill the table, marking the best success and the lowest cost of each block."""
        if message.which != self.which or message.box != self.box:
            return
        self.table_rows = message.rows
        if self._columns_box != self.box:  # the cost headers name the box
            self._set_columns(self.app.size.width)
        else:
            self._fill()
        n_runs = len(self._done_keys or ())
        head = Text(title(self.which), style="bold").append(f" · costs on the {self.box}'s box", style="bold")
        head.append(f"   {n_runs} finished run{'s' * (n_runs != 1)}, {len(message.rows)} cells", style="dim")
        self.query_one("#which", Static).update(head)
        legend = Text("mean ± std over seeds · ")
        legend.append("▲ best success", style="bold green").append(" · ")
        legend.append("▼ lowest cost", style="bold cyan").append(" (per task, mixture and config) · ")
        legend.append(
            "paper: its Table I" + (" (success/cost) · n: seeds · ·r: release variant" if self.narrow else ""),
            style="dim",
        )
        legend.append_text(config_legend(self.table_rows))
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
            success = Text(t[6] + (" ▲" if r.best_success else "  "), style="bold green" if r.best_success else "")
            cost = Text(t[7] + (" ▼" if r.lowest_cost else "  "), style="bold cyan" if r.lowest_cost else "")
            if self.narrow:
                algo = t[2] + ("·r" if r.cell.variant == "release" else "")
                paper = f"{r.paper.success:.3f}/{r.paper.cost:.2f}" if r.paper else "-"
                success.plain = success.plain.replace(" ± ", "±")
                cost.plain = cost.plain.replace(" ± ", "±")
                where = f"{SHORT_TASKS.get(r.cell.task, r.cell.task)} {r.cell.mix}" if first else ""
                table.add_row(where, algo, t[4], t[5], success, cost, Text(paper, style="dim"))
            else:
                cells = [
                    t[0] if first else "",
                    t[1] if first else "",
                    t[2],
                    t[3],
                    t[4],
                    t[5],
                    success,
                    cost,
                    t[8],
                    t[9],
                ]
                table.add_row(*cells, Text(t[10], style="dim"), Text(t[11], style="dim"))

    def action_toggle_box(self) -> None:
        """Switch the costs between the paper's box and the release's."""
        self.box = "release" if self.box == "paper" else "paper"
        self._read_table()

    def action_toggle_which(self) -> None:
        """Switch between the final and the best periodic evaluation."""
        self.which = "best" if self.which == "final" else "final"
        self._read_table()

    def _export(self, suffix: str, text: str) -> None:
        if not self.table_rows:
            self.notify("nothing to export: no finished run yet", severity="warning")
            return
        path = self.rbsl.root / f"table_{self.which}{'' if self.box == 'paper' else '_release_box'}.{suffix}"
        atomic_write_bytes(path, text.encode())
        self.notify(f"written: {path}")

    def action_export_markdown(self) -> None:
        """Write ``<root>/table_<which>.md`` (``table_<which>_release_box.md`` on the release's box)."""
        self._export("md", to_markdown(self.table_rows, self.which))

    def action_export_csv(self) -> None:
        """Write ``<root>/table_<which>.csv``."""
        self._export("csv", to_csv(self.table_rows, self.which))


def config_legend(rows: list[SummaryRow]) -> Text:
    """The lines under the table: what each config's note number sets, and runs counted once."""
    out = Text()
    lines = notes(rows)
    if lines:
        out.append("\n" + "\n".join(lines), style="yellow")
    return out
