"""The datasets screen: the shipped datasets and local ones, each with its card."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, VerticalScroll
from textual.events import Resize
from textual.message import Message
from textual.screen import Screen
from textual.widgets import DataTable, Header, Static

from ..widgets.footer import KeysFooter
from ..widgets.table import Table

if TYPE_CHECKING:
    from ..app import RbslApp

COLUMNS: tuple[str, ...] = ("source", "file", "task", "policy", "episodes", "success", "cost ret", "MB")
WIDE_AT = 140


def dataset_folders(root: Path, data_dir: Path | None) -> list[tuple[str, Path]]:
    """``(label, folder)``: the shipped folder, then ``--data-dir``, ``./datasets`` and the runs' data folders.

    Folders are shown as they were given (relative ones stay relative); one named twice is listed once.
    """
    from rbsl_lab.data.catalog import shipped_datasets_dir

    shipped = shipped_datasets_dir()
    out: list[tuple[str, Path]] = [("shipped", shipped)]
    seen = {shipped.resolve()}
    candidates = [p for p in (data_dir, Path("datasets")) if p is not None]
    for record in sorted(root.glob("**/data.json")) if root.is_dir() else []:
        try:
            candidates.append(Path(json.loads(record.read_text())["data_dir"]))
        except (OSError, ValueError, KeyError, TypeError):
            continue
    for c in candidates:
        if c.resolve() not in seen and c.is_dir():
            seen.add(c.resolve())
            out.append(("local", c))
    return out


def list_all(root: Path, data_dir: Path | None) -> list[dict[str, Any]]:
    """Every dataset of :func:`dataset_folders`, as ``rbsl_lab.data.catalog.list_datasets`` rows."""
    from rbsl_lab.data.catalog import list_datasets

    rows = []
    for label, folder in dataset_folders(root, data_dir):
        for r in list_datasets(folder):
            rows.append({**r, "source": label, "folder": str(folder)})
    return rows


class DatasetsLoaded(Message):
    """The listing, read in a worker."""

    def __init__(self, rows: list[dict[str, Any]]) -> None:
        super().__init__()
        self.rows = rows


class DatasetsScreen(Screen[None]):
    """A table of datasets; the highlighted one's card beside it."""

    CSS_PATH = "datasets.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "app.pop_screen", "Back")]

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[dict[str, Any]] = []
        self.narrow = False

    @property
    def rbsl(self) -> RbslApp:
        """The app, typed."""
        return self.app  # type: ignore[return-value]

    def compose(self) -> ComposeResult:
        """Table and card."""
        yield Header()
        with Horizontal(id="body"):
            yield Table(id="datasets", cursor_type="row", zebra_stripes=True)
            with VerticalScroll(id="cardbox"):
                yield Static(id="card")
        yield KeysFooter()

    def on_mount(self) -> None:
        """Columns, then the listing."""
        self._set_columns(self.app.size.width)
        self.query_one(DataTable).focus()
        self._read_listing()

    def _set_columns(self, width: int) -> None:
        self.narrow = width < WIDE_AT
        self.set_class(self.narrow, "narrow")
        table = self.query_one(DataTable)
        if table.columns:
            table.clear(columns=True)
        for h in COLUMNS:
            if not (self.narrow and h in ("task", "MB")):
                table.add_column(h, key=h)
        self._fill()

    def on_resize(self, event: Resize) -> None:
        """The card below the table on a narrow terminal, beside it on a wide one."""
        if (event.size.width < WIDE_AT) != self.narrow:
            self._set_columns(event.size.width)

    @work(thread=True, exclusive=True, group="datasets", exit_on_error=False)
    def _read_listing(self) -> None:
        self.post_message(DatasetsLoaded(list_all(self.rbsl.root, self.rbsl.data_dir)))

    def on_datasets_loaded(self, message: DatasetsLoaded) -> None:
        """Fill the table."""
        self.rows = message.rows
        self._fill()

    def _fill(self) -> None:
        table = self.query_one(DataTable)
        table.clear()
        for r in self.rows:
            problem = r.get("error") or r.get("problem")  # error: the file fails to load (catalog)
            if problem:
                cells = [r["source"], r["file"], "", Text(problem, style="red"), "", "", "", f"{r['size_mb']:.2f}"]
            else:
                cells = [
                    r["source"], r["file"], r.get("task") or "?", r.get("mixture") or r.get("policy") or "?",
                    str(r.get("episodes") or 0), f"{r.get('success_rate') or 0.0:.3f}",
                    f"{r.get('mean_cost_return') or 0.0:.2f}", f"{r['size_mb']:.2f}",
                ]  # fmt: skip
            if self.narrow:
                cells = [c for h, c in zip(COLUMNS, cells, strict=True) if h not in ("task", "MB")]
            table.add_row(*cells)
        self._show_card(table.cursor_row if self.rows else 0)

    @on(DataTable.RowHighlighted)
    def _highlighted(self, event: DataTable.RowHighlighted) -> None:
        self._show_card(event.cursor_row)

    def _show_card(self, index: int) -> None:
        card = self.query_one("#card", Static)
        if not 0 <= index < len(self.rows):
            card.update("no datasets found")
            return
        r = self.rows[index]
        path = Path(r["folder"]) / r["file"]
        text = Text(str(path), style="bold")
        try:
            data = json.loads(path.with_suffix(".json").read_text())
        except (OSError, ValueError):
            card.update(text.append("\nno readable card", style="red"))
            return
        for key, value in data.items():
            shown = json.dumps(value) if isinstance(value, dict | list) else str(value)
            text.append(f"\n{key}: ", style="cyan").append(shown)
        card.update(text)
