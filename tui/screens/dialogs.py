"""Small modal dialogs: cancelling a run, quitting with runs active, evaluating at another limit."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from textual import on
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.events import Resize
from textual.screen import ModalScreen
from textual.widgets import Button, Checkbox, Input, Label, Static

from .compact import apply_compact


class ConfirmCancelScreen(ModalScreen[bool]):
    """Cancelling is destructive: ask first (``y`` cancels; ``n``, esc or a click on "keep" do not).

    Args:
        key: The run's name.
        queued: It waits in the app's queue (taking it off drops it) rather than running.
    """

    CSS_PATH = "dialogs.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("y", "choose(True)", "Cancel it"),
        Binding("n", "choose(False)", "Keep it"),
        Binding("escape", "choose(False)", "Keep it", show=False),
    ]

    def __init__(self, key: str, queued: bool) -> None:
        super().__init__()
        self.key, self.queued = key, queued

    def on_mount(self) -> None:
        """Focus "keep" (enter keeps the run: only ``y`` or a click cancels); compact on a small terminal."""
        apply_compact(self, self.app.size.height)
        self.query_one("#no", Button).focus()

    def compose(self) -> ComposeResult:
        """The question and two buttons."""
        if self.queued:
            question = f"[b]Take {self.key} off the queue?[/b]"
            hint = "It has not started: nothing of it is on disk, and the form can queue it again."
        else:
            question = f"[b]Cancel {self.key}?[/b]"
            hint = (
                "It gets SIGTERM, stops at its next step and ends 'cancelled';\n"
                "r resumes it later from its last checkpoint."
            )
        with Vertical(classes="dialog"):
            yield Static(question, classes="question", markup=True)
            yield Static(hint, classes="hint")
            with Horizontal(classes="buttons"):
                yield Button("Cancel it (y)", id="yes", variant="error")
                yield Button("Keep it (n / esc)", id="no", variant="primary")

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_choose(self, choice: bool) -> None:
        """Close with ``choice``."""
        self.dismiss(choice)


class QuitScreen(ModalScreen[str | None]):
    """Runs this app started are active: keep them running after it quits, or stop them (SIGTERM).

    Args:
        active: Runs this app started that are running (the only ones quitting may stop).
        queued: Runs in its queue, not started.
        elsewhere: Runs under the root that others started (a sweep, another terminal): named
            so the user knows they are left alone.
    """

    CSS_PATH = "dialogs.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("k", "choose('keep')", "Keep running"),
        Binding("s", "choose('stop')", "Stop them"),
        Binding("escape", "choose(None)", "Back"),
    ]

    def __init__(self, active: int, queued: int, elsewhere: int = 0) -> None:
        super().__init__()
        self.active, self.queued, self.elsewhere = active, queued, elsewhere

    def on_mount(self) -> None:
        """Compact on a small terminal."""
        apply_compact(self, self.app.size.height)

    def compose(self) -> ComposeResult:
        """The question and three buttons."""
        parts = [f"{self.active} run{'s' * (self.active != 1)} this app started running"] if self.active else []
        parts += [f"{self.queued} queued"] if self.queued else []
        runs = " and ".join(parts)
        queue = (
            f"\n{self.queued} queued run{'s' * (self.queued != 1)} not started yet: the queue lives in the app "
            "and is dropped when it quits."
            if self.queued
            else ""
        )
        others = (
            f"\n{self.elsewhere} more run{'s' * (self.elsewhere != 1)} under the root, started elsewhere "
            "(a sweep, another terminal), go on either way."
            if self.elsewhere
            else ""
        )
        with Vertical(classes="dialog"):
            yield Static(f"[b]Quit with {runs}?[/b]{queue}{others}", classes="question")
            yield Static(
                "Keep: they go on in the background; reopen the app to watch them.\n"
                "Stop: each gets SIGTERM, ends 'cancelled' and can be resumed later.",
                classes="hint",
            )
            with Horizontal(classes="buttons"):
                yield Button("Keep running (k)", id="keep", variant="primary")
                yield Button("Stop them (s)", id="stop", variant="error")
                yield Button("Back (esc)", id="back")

    @on(Button.Pressed)
    def _pressed(self, event: Button.Pressed) -> None:
        self.dismiss(None if event.button.id == "back" else event.button.id)

    def action_choose(self, choice: str | None) -> None:
        """Close with ``choice``."""
        self.dismiss(choice)


@dataclass(frozen=True)
class EvalRequest:
    """What to evaluate.

    Attributes:
        episodes: Episodes per checkpoint.
        limit: Constraint limit l for switching (``None``: the run's own).
        no_recovery: Act with pi_g only.
    """

    episodes: int
    limit: float | None
    no_recovery: bool


def check_eval(episodes: str, limit: str) -> tuple[dict[str, str], EvalRequest | None]:
    """The eval dialog's fields, checked as ``rbsl-lab eval`` checks them."""
    from rbsl_lab.algos.config import check_cost_limit
    from rbsl_lab.errors import InvalidOptionError

    errors: dict[str, str] = {}
    n = 0
    try:
        n = int(episodes)
        if n < 1:
            errors["episodes"] = f"expected a number >= 1, got {n}"
    except ValueError:
        errors["episodes"] = f"expected a whole number, got {episodes!r}"
    lim: float | None = None
    if limit.strip():
        try:
            lim = float(limit)
            check_cost_limit(lim)
        except InvalidOptionError as exc:
            errors["limit"] = str(exc)
        except ValueError:
            errors["limit"] = f"expected a number of violations per episode, got {limit!r}"
    return errors, (None if errors else EvalRequest(n, lim, False))


class EvalScreen(ModalScreen[EvalRequest | None]):
    """Ask for episodes, a limit and pi_g-only; returns an :class:`EvalRequest`."""

    CSS_PATH = "dialogs.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "dismiss(None)", "Back")]

    def __init__(self, default_limit: float | None, is_rbsl: bool) -> None:
        super().__init__()
        self.default_limit = default_limit
        self.is_rbsl = is_rbsl

    def compose(self) -> ComposeResult:
        """Two fields, a checkbox, two buttons."""
        with Vertical(classes="dialog"):
            yield Static("[b]Evaluate the run's final and best checkpoints[/b] (as rbsl-lab eval; each result is kept)")
            yield Label("episodes per checkpoint")
            yield Input("20", id="episodes")
            yield Label("", id="episodes-error", classes="error")
            default = "" if self.default_limit is None else f"{self.default_limit:g}"
            yield Label(f"limit l, violations per episode (empty: the run's own, {default or '-'})")
            yield Input(default, id="limit")
            yield Label("", id="limit-error", classes="error")
            if self.is_rbsl:
                yield Checkbox("pi_g only (no recovery policy)", id="no-recovery")
            with Horizontal(classes="buttons"):
                yield Button("Evaluate", id="go", variant="primary")
                yield Button("Back (esc)", id="back")

    def on_mount(self) -> None:
        """Start in the first field; compact on a small terminal."""
        apply_compact(self, self.app.size.height)
        self.query_one("#episodes", Input).focus()

    def on_resize(self, event: Resize) -> None:
        """Compact on a small terminal."""
        apply_compact(self, event.size.height)

    @on(Input.Submitted)
    @on(Button.Pressed, "#go")
    def _go(self) -> None:
        errors, req = check_eval(self.query_one("#episodes", Input).value, self.query_one("#limit", Input).value)
        for name in ("episodes", "limit"):
            self.query_one(f"#{name}-error", Label).update(errors.get(name, ""))
        if req is not None:
            no_rec = self.is_rbsl and self.query_one("#no-recovery", Checkbox).value
            self.dismiss(EvalRequest(req.episodes, req.limit, no_rec))

    @on(Button.Pressed, "#back")
    def _back(self) -> None:
        self.dismiss(None)
