"""``rbsl-lab tui``: launch, watch and compare training runs from a terminal.

The app is small: it owns the runs root, the scanner that reads the run directories, the queue
that starts runs as subprocesses, and a timer that refreshes everything; each screen lives in
``screens/`` with its ``.tcss`` beside it.
"""

from __future__ import annotations

import gc
import signal
import threading
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from textual import work
from textual.app import App, SystemCommand
from textual.binding import Binding, BindingType
from textual.css.query import NoMatches
from textual.message import Message
from textual.screen import Screen

from rbsl_lab.run_state import RunLockedError, cancel_run

from .launcher import Job, Launcher
from .model import RunRow, RunScanner
from .screens.dialogs import ConfirmCancelScreen, QuitScreen
from .screens.help import HelpScreen
from .screens.runs import RunsScreen

if TYPE_CHECKING:
    from .screens.detail import DetailScreen


@dataclass
class RunsScanned(Message):
    """A scan of the runs root finished (posted by the scan worker)."""

    rows: list[RunRow]


def _placeholder(job: Job, state: str, error: str | None = None) -> RunRow:
    """A row for a job whose directory does not exist yet (queued, or failed before it)."""
    args = dict(zip(job.argv[1::2], job.argv[2::2], strict=False)) if job.kind == "train" else {}
    return RunRow(
        key=job.run_dir.name, path=job.run_dir, algo=args.get("--algo", "?"), task=args.get("--task", "?"),
        mix=args.get("--mix", "?"), seed=int(args.get("--seed", -1)), preset=args.get("--preset", "?"),
        variant=args.get("--variant", "?"), state=state, error=error,
    )  # fmt: skip


def _claimed_by(row: RunRow, job: Job) -> bool:
    """Whether the run's state file was written by ``job``'s process (not by an earlier session)."""
    return row.started is not None and job.started_at is not None and row.started >= job.started_at


def merge_jobs(rows: list[RunRow], launcher: Launcher, root: Path) -> list[RunRow]:
    """The scanned rows with the app's own queue laid over them.

    A queued job shows as ``queued``; a started one whose process is alive but whose directory
    does not say ``running`` yet (Python is still importing) as ``running`` and ``starting``; one
    that exited with an error before writing its directory as ``failed`` with its last log line.
    """
    by_path = {r.path: r for r in rows}
    order = [r.path for r in rows]
    latest: dict[Path, Job] = {}
    for job in launcher.jobs:
        latest[job.run_dir] = job
    for path, job in latest.items():
        row = by_path.get(path)
        key = str(path.relative_to(root)) if path.is_relative_to(root) else str(path)
        state = job.state
        if state == "queued":
            by_path[path] = replace(row or _placeholder(job, "queued"), state="queued", key=key)
        elif state == "active" and (row is None or (row.state != "running" and not _claimed_by(row, job))):
            by_path[path] = replace(row or _placeholder(job, "running"), state="running", starting=True, key=key)
        elif state == "exited" and row is None and job.proc is not None and job.proc.returncode == -signal.SIGTERM:
            by_path[path] = replace(_placeholder(job, "cancelled", "cancelled before it started"), key=key)
        elif state == "exited" and row is None and job.error_line() is not None:
            by_path[path] = replace(_placeholder(job, "failed", job.error_line()), key=key)
        if path not in order and path in by_path:
            order.append(path)
    return [by_path[p] for p in order]


class RbslApp(App[None]):
    """The rbsl-lab terminal app.

    Args:
        root: Folder holding the run directories (created when the first run starts).
        refresh_interval: Seconds between rescans of the root (tests use a short one).
        limit: Runs at once (default: the machine's cores).
        data_dir: ``--data-dir`` for the runs it starts (default: the shipped datasets).
        freeze_gc: Once the warm-up has imported torch, move every object there is out of the
            garbage collector's sight (``gc.freeze``): a full collection then looks at the few
            objects made since, not at ~200 000 long-lived ones (~250 ms, now and then, in the
            middle of a key press). For the ``rbsl-lab tui`` process, which is the app's own.
        notice: A line shown once the app is up (``rbsl-lab tui`` created the root, say).
    """

    CSS_PATH = "app.tcss"
    TITLE = "rbsl-lab"
    #: Seconds that quitting with "stop" waits for a just-started run to take its run directory.
    CLAIM_WAIT = 60.0
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("ctrl+q", "quit", "Quit", priority=True),
        Binding("f1", "help", "Help"),
        Binding("question_mark", "help", "Help", show=False),
    ]

    def __init__(
        self,
        root: Path,
        refresh_interval: float = 1.0,
        limit: int | None = None,
        data_dir: Path | None = None,
        *,
        freeze_gc: bool = False,
        notice: str | None = None,
        cost_box: str = "paper",
    ) -> None:
        super().__init__()
        self.freeze_gc = freeze_gc
        self.notice = notice
        #: The summary screen's first cost box (``rbsl-lab tui --cost-box``).
        self.cost_box = cost_box
        self.root = root
        self.refresh_interval = refresh_interval
        self.data_dir = data_dir
        self.scanner = RunScanner(root)
        self.launcher = Launcher(root, limit, data_dir)
        self.rows: list[RunRow] = []
        self.scans = 0
        self.sub_title = str(root)
        #: Set while quitting waits for starting runs to take their directories (ctrl+q again: stop now).
        self.stopping: threading.Event | None = None
        self._detail: DetailScreen | None = None
        #: Set once the warm-up import has finished (or failed): the UI loop has the GIL to itself.
        self.warmed = threading.Event()

    def on_mount(self) -> None:
        """Show the runs, then keep them fresh."""
        self.push_screen(RunsScreen())
        self.refresh_runs()
        self.set_interval(self.refresh_interval, self.refresh_runs)
        self.set_timer(0.5, self._warm_up)
        if self.notice:
            self.notify(self.notice, timeout=8)

    @work(thread=True, exclusive=True, group="warm", exit_on_error=False)
    def _warm_up(self) -> None:
        """Import the library's config rules (torch) off the UI loop, before the form needs them."""
        try:
            import rbsl_lab.algos.config
            import rbsl_lab.sweep  # noqa: F401

            if self.freeze_gc:
                gc.freeze()  # no collect first: that alone would hold the UI for ~250 ms
        finally:
            self.warmed.set()

    @property
    def starting_up(self) -> bool:
        """Whether the start-up work is still to come: the warm-up import or building the run screen.

        Both run on timers a moment after the first paint; the warm-up's import holds the GIL for
        a second or more. Tests that compare pictures wait for this to be false, so that neither
        lands between a key press and the picture.
        """
        return not (self.warmed.is_set() and self._detail is not None)

    def refresh_runs(self) -> None:
        """Rescan the root in a thread (a scan still in progress is left to finish)."""
        self.launcher.reap()
        self._scan()

    @work(thread=True, exclusive=True, group="scan", exit_on_error=False)
    def _scan(self) -> None:
        self.post_message(RunsScanned(self.scanner.scan()))

    def on_runs_scanned(self, message: RunsScanned) -> None:
        """Lay the queue over the scan, start queued runs with free slots, tell the screens."""
        mine = {j.run_dir for j in self.launcher.active()}
        elsewhere = sum(r.state == "running" and r.path not in mine for r in message.rows)
        started = self.launcher.pump(elsewhere)
        for job in started:
            if job.start_error is not None:
                self.notify(f"{job.run_dir.name}: {job.start_error}", severity="error", timeout=10)
        self.rows = merge_jobs(message.rows, self.launcher, self.root)
        self.scans += 1
        if self.scans == 1:
            self.set_timer(0.3, self._prepare_detail)  # once the first table is painted
        for screen in self.screen_stack:
            updated = getattr(screen, "runs_updated", None)
            if updated is not None:
                try:
                    updated(self.rows)
                except NoMatches:  # a screen still composing: its on_mount reads the rows itself
                    pass
        if started:
            self.set_timer(0.05, self.refresh_runs)

    def detail_screen(self) -> DetailScreen:
        """The run screen: built on first use and installed, so closing it keeps it for the next run."""
        from .screens.detail import DetailScreen

        if self._detail is None:
            self._detail = DetailScreen()
            self.install_screen(self._detail, "detail")
        return self._detail

    def _prepare_detail(self) -> None:
        """Build the run screen while the user reads the table, so that even the first open is quick.

        Composing its ~40 widgets and reading its CSS (which restyles the whole app) takes a few
        hundred ms; pushing a screen that already runs only shows it. These are the two steps of
        Textual's ``push_screen`` that build a screen (``_load_screen_css``, ``_register``); a
        Textual without them leaves the building to the first open.
        """
        screen = self.detail_screen()
        load_css = getattr(self, "_load_screen_css", None)
        register = getattr(self, "_register", None)
        if screen.is_attached or load_css is None or register is None:  # built already
            return
        try:
            load_css(screen)
            register(self, screen)
        except (TypeError, AttributeError):  # another Textual's signatures: the first open builds it
            return

    def open_run(self, run_dir: Path) -> None:
        """Show a run on the run screen (one screen, reused: composing and styling it anew is slow)."""
        screen = self.detail_screen()
        if screen in self.screen_stack:  # open from the palette while it is shown: show the run there
            while self.screen is not screen:
                self.pop_screen()
            screen.show_run(run_dir)
            return
        screen.show_run(run_dir)
        self.push_screen(screen)

    def row(self, path: Path) -> RunRow | None:
        """The latest row of a run directory."""
        return next((r for r in self.rows if r.path == path), None)

    # actions shared by the screens -------------------------------------------------------
    def ask_cancel(self, row: RunRow) -> None:
        """Ask before cancelling a run (``c``): cancelling is destructive, so a stray key is harmless.

        A run with nothing to cancel says so at once, without asking.
        """
        queued = any(j.run_dir == row.path for j in self.launcher.queued())
        if not queued and row.state != "running":
            self.notify(f"{row.key}: {row.state}, nothing to cancel", severity="warning")
            return

        def decided(yes: bool | None) -> None:
            if yes:
                self.cancel(self.row(row.path) or row)  # the row as it is now, not as it was asked about

        self.push_screen(ConfirmCancelScreen(row.key, queued), decided)

    def cancel(self, row: RunRow) -> None:
        """Cancel a run: drop it from the queue, or send its owner SIGTERM (it ends ``cancelled``)."""
        if self.launcher.drop_queued(row.path):
            self.notify(f"{row.key}: taken off the queue")
        elif row.state == "running":
            job = self.launcher.job_for(row.path)
            try:
                pid = cancel_run(row.path)
            except RunLockedError:
                if job is None or job.proc is None or job.state != "active":
                    self.notify(f"{row.key}: not running", severity="warning")
                    return
                job.proc.terminate()  # still starting: it has not claimed the directory yet
                pid = job.proc.pid
            self.notify(f"{row.key}: cancelling (SIGTERM to process {pid}); it can be resumed")
        else:
            self.notify(f"{row.key}: {row.state}, nothing to cancel", severity="warning")
        self.refresh_runs()

    def resume(self, row: RunRow) -> None:
        """Queue ``rbsl-lab train --resume`` for a cancelled, interrupted or failed run."""
        if row.state not in ("cancelled", "interrupted", "failed") or not (row.path / "config.json").exists():
            self.notify(f"{row.key}: {row.state}, nothing to resume", severity="warning")
            return
        self.launcher.submit_resume(row.path)
        self.notify(f"{row.key}: resume queued")
        self.refresh_runs()

    def own_active(self) -> list[Job]:
        """The runs this app started whose processes are alive (the only ones quitting may stop)."""
        return self.launcher.active()

    def active_elsewhere(self) -> list[RunRow]:
        """Runs running under the root that others started (a sweep, another terminal, an earlier app)."""
        mine = {j.run_dir for j in self.launcher.jobs if j.proc is not None}
        return [r for r in self.rows if r.state == "running" and r.path not in mine]

    async def action_quit(self) -> None:
        """Quit; with runs of its own active or queued, first ask whether to keep or stop them.

        Runs that others started are never offered for stopping: the dialog only says they go on.
        """
        if self.stopping is not None:  # ctrl+q again while waiting for starting runs: stop them now
            self.stopping.set()
            return
        active, queued = self.own_active(), self.launcher.queued()
        if not active and not queued:
            self.exit()
            return

        def decided(choice: str | None) -> None:
            if choice == "stop":
                self.launcher.jobs = [j for j in self.launcher.jobs if j.proc is not None]
                self.stopping = threading.Event()
                self._stop_and_exit(self.own_active(), self.stopping)
            elif choice == "keep":
                self.exit()

        self.push_screen(QuitScreen(len(active), len(queued), len(self.active_elsewhere())), decided)

    @work(thread=True, exclusive=True, group="quit", exit_on_error=False)
    def _stop_and_exit(self, active: list[Job], give_up: threading.Event) -> None:
        """SIGTERM every run this app started that is still active (each records ``cancelled``), then quit.

        A run the app has just started may still be importing, with no state file yet: it is
        given time to take its directory first, so that it too ends ``cancelled``, resumable.
        """
        starting = []
        for job in active:
            if job.state != "active":
                continue  # it ended meanwhile
            if not job.owns_run():
                starting.append(job)
                continue
            try:
                cancel_run(job.run_dir)
            except RunLockedError:
                pass  # it ended meanwhile
        if starting:
            n = len(starting)
            self.call_from_thread(
                self.notify,
                f"waiting for {n} starting run{'s' * (n != 1)} to take {'their' if n != 1 else 'its'} directory, "
                "then stopping (ctrl+q: stop now; it then records nothing)",
                timeout=self.CLAIM_WAIT,
            )
            self.launcher.stop_when_owned(starting, self.CLAIM_WAIT, give_up)
        self.call_from_thread(self.exit)

    def action_help(self) -> None:
        """Show the keys and what the states mean."""
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def _screen_action(self, name: str) -> None:
        """Run ``action_<name>`` of the topmost screen that has it (the palette's entries)."""
        for screen in reversed(self.screen_stack):
            method = getattr(screen, f"action_{name}", None)
            if method is not None:
                method()
                return
        self.notify(f"{name.replace('_', ' ')}: not available here", severity="warning")

    def get_system_commands(self, screen: Screen[Any]) -> Iterable[SystemCommand]:
        """The palette (ctrl+p): every action of every screen, plus Textual's own."""
        yield from super().get_system_commands(screen)
        entries = [
            ("New run or grid", "Open the new-run form", "new_run"),
            ("Open run", "The highlighted run's curves, config and log", "open_run"),
            ("Cancel run", "Cancel the highlighted run (SIGTERM; resumable)", "cancel_run"),
            ("Resume run", "Resume the highlighted cancelled, interrupted or failed run", "resume_run"),
            ("Evaluate run", "Evaluate the run's checkpoints, with another limit if you like", "evaluate"),
            ("Render 3-D rollout", "Write the run's final episodes as a 3-D HTML page", "render"),
            ("Summary (Table I)", "Finished runs in the paper's Table I layout", "summary"),
            ("Datasets", "The shipped and local datasets with their cards", "datasets"),
            ("Toggle final/best evaluation", "Summary: final or best periodic evaluation", "toggle_which"),
            ("Export Markdown", "Summary: write the table as Markdown", "export_markdown"),
            ("Export CSV", "Summary: write the table as CSV", "export_csv"),
            ("Filter runs", "Focus the free-text filter", "focus_filter"),
            ("Sort runs", "Sort the runs by the next column", "sort_next"),
            ("Refresh", "Rescan the runs root now", "refresh"),
        ]
        for title, help_text, name in entries:
            yield SystemCommand(title, help_text, lambda n=name: self._screen_action(n))
        yield SystemCommand("Help", "Keys and states", self.action_help)

    def action_refresh(self) -> None:
        """Rescan now."""
        self.refresh_runs()
