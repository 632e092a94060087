"""The new-run form: one run or a whole grid, checked as you type with the CLI's own rules."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

from rich.text import Text
from textual import on, work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, VerticalScroll
from textual.events import Resize
from textual.message import Message
from textual.screen import Screen
from textual.widgets import Button, Header, Input, Label, Select, Static

from ..plan import Checked, FormValues, check_form
from ..widgets.footer import KeysFooter
from .compact import apply_compact

if TYPE_CHECKING:
    from ..app import RbslApp

#: field -> (label, hint)
TEXT_FIELDS: dict[str, tuple[str, str]] = {
    "algos": ("algorithm(s)", "comma-separated: gcsl, wgcsl, gofar, amlag, rbsl"),
    "tasks": ("task(s)", "reach, push, pickandplace, slide, or all"),
    "mixes": ("mixture(s)", "expert-random shares, e.g. 0.5-0.5, 0.1-0.9"),
    "seeds": ("seed(s)", "e.g. 0,1,2"),
    "sets": ("--set overrides", "FIELD=VALUE separated by spaces, e.g. cycles=50 eval_every=10"),
}


class FormChecked(Message):
    """A check of the form finished (posted by the check worker)."""

    def __init__(self, values: FormValues, checked: Checked, launch: bool) -> None:
        super().__init__()
        self.values, self.checked, self.launch = values, checked, launch


class NewRunScreen(Screen[None]):
    """Algorithms x tasks x mixtures x seeds, a preset, a variant and overrides; launch them."""

    CSS_PATH = "new_run.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("ctrl+l", "launch", "Launch", priority=True),
        Binding("escape", "app.pop_screen", "Back"),
    ]

    def __init__(self, values: FormValues | None = None) -> None:
        super().__init__()
        self.initial = values or FormValues()

    @property
    def rbsl(self) -> RbslApp:
        """The app, typed."""
        return self.app  # type: ignore[return-value]

    def compose(self) -> ComposeResult:
        """A label, an input and an error line per field."""
        yield Header()
        with VerticalScroll(id="form"):
            for name, (label, hint) in TEXT_FIELDS.items():
                if name == "sets":
                    yield from self._selects()
                with Horizontal(classes="field"):
                    yield Label(label, classes="name")
                    yield Input(getattr(self.initial, name), placeholder=hint, id=name)
                yield Label("", id=f"{name}-error", classes="error")
            with Horizontal(classes="field"):
                yield Label("runs at once", classes="name")
                yield Input(str(self.rbsl.launcher.limit), id="limit", type="integer")
            yield Label("", id="limit-error", classes="error")
            yield Label("", id="plan-error", classes="error")
            yield Static("checking…", id="preview")
            with Horizontal(id="buttons"):
                yield Button("Launch (ctrl+l)", id="launch", variant="primary")
                yield Button("Back (esc)", id="back")
        yield KeysFooter()

    def _selects(self) -> ComposeResult:
        with Horizontal(classes="field"):
            yield Label("preset", classes="name")
            yield Select(
                [
                    ("smoke (seconds)", "smoke"),
                    ("tiny (a minute or two)", "tiny"),
                    ("small (~10 min a run)", "small"),
                    ("paper (hours)", "paper"),
                ],
                value=self.initial.preset, allow_blank=False, id="preset",
            )  # fmt: skip
            yield Label("variant", classes="name short")
            yield Select(
                [("paper", "paper"), ("release", "release")], value=self.initial.variant, allow_blank=False,
                id="variant",
            )  # fmt: skip
        yield Label("", id="preset-error", classes="error")
        yield Label("", id="variant-error", classes="error")

    def on_mount(self) -> None:
        """Focus the first field and check the defaults."""
        apply_compact(self, self.app.size.height)
        for label in self.query("Label.error"):
            label.display = False
        self.query_one("#algos", Input).focus()
        self._run_check(self.values(), launch=False)

    def on_resize(self, event: Resize) -> None:
        """Compact fields on a small terminal."""
        apply_compact(self, event.size.height)

    def values(self) -> FormValues:
        """The form as text."""

        def text(name: str) -> str:
            return self.query_one(f"#{name}", Input).value

        def choice(name: str) -> str:
            v = self.query_one(f"#{name}", Select).value
            return v if isinstance(v, str) else ""

        return FormValues(
            text("algos"),
            text("tasks"),
            text("mixes"),
            text("seeds"),
            choice("preset"),
            choice("variant"),
            text("sets"),
        )

    @work(thread=True, exclusive=True, group="check", exit_on_error=False)
    def _run_check(self, values: FormValues, launch: bool) -> None:
        checked = check_form(values, self.rbsl.root, self.rbsl.data_dir)
        self.post_message(FormChecked(values, checked, launch))

    @on(Input.Changed)
    @on(Select.Changed)
    def _changed(self) -> None:
        self._run_check(self.values(), launch=False)

    def _show_error(self, name: str, message: str) -> None:
        label = self.query_one(f"#{name}-error", Label)
        label.update(message)
        label.display = bool(message)

    def _limit(self) -> int | None:
        text = self.query_one("#limit", Input).value
        try:
            n = int(text)
        except ValueError:
            n = 0
        error = "" if n >= 1 else f"expected a number >= 1, got {text!r}"
        self._show_error("limit", error)
        return n if n >= 1 else None

    def on_form_checked(self, message: FormChecked) -> None:
        """Show the messages and the plan; launch if asked and the form is valid."""
        if message.values != self.values():
            return  # an older check: a newer one is on its way
        errors = message.checked.errors
        for name in ("algos", "tasks", "mixes", "seeds", "preset", "variant", "sets", "plan"):
            self._show_error(name, errors.get(name, ""))
        limit = self._limit()
        preview = self.query_one("#preview", Static)
        if errors or limit is None:
            preview.update(Text("fix the fields marked above: nothing will launch", style="bold red"))
            if message.launch:
                self.notify("the form has errors: nothing launched", severity="error")
            return
        counts = message.checked.counts()
        n = len(message.checked.runs)
        words = {"train": "new", "resume": "to resume", "skip-done": "finished (skipped)",
                 "skip-running": "running (skipped)"}  # fmt: skip
        parts = [f"{counts[k]} {w}" for k, w in words.items() if counts.get(k)]
        head = Text(f"{n} run{'s' * (n != 1)}: " + ", ".join(parts), style="bold")
        for run in message.checked.runs[:6]:
            head.append(f"\n  {run.action:<12} {run.run_dir}", style="dim")
        if n > 6:
            head.append(f"\n  … and {n - 6} more", style="dim")
        preview.update(head)
        if message.launch:
            self._launch(message.checked, limit)

    def _launch(self, checked: Checked, limit: int) -> None:
        launcher = self.rbsl.launcher
        launcher.limit = limit
        busy = {j.run_dir for j in launcher.jobs if j.state in ("queued", "active")}
        todo = [r for r in checked.runs if r.action in ("train", "resume") and r.run_dir not in busy]
        for run in todo:
            launcher.submit(run.run_dir, run.argv, "resume" if run.action == "resume" else "train")
        skipped = len(checked.runs) - len(todo)
        note = f" ({skipped} skipped: finished, running or queued)" if skipped else ""
        self.notify(f"{len(todo)} run{'s' * (len(todo) != 1)} queued, at most {limit} at once{note}")
        self.rbsl.refresh_runs()
        self.app.pop_screen()

    @on(Button.Pressed, "#launch")
    def action_launch(self) -> None:
        """Check the form once more and launch its runs (nothing launches with an error)."""
        self._run_check(self.values(), launch=True)

    @on(Input.Submitted)
    def _submitted(self) -> None:
        self.focus_next()  # enter moves on; launching is ctrl+l or the button

    @on(Button.Pressed, "#back")
    def _back(self) -> None:
        self.app.pop_screen()
