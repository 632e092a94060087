"""A run's screen: live curves with the limit line, its evaluations, resolved config and log.

Actions: cancel, resume, evaluate (as ``rbsl-lab eval``, with another limit: ``tui/evaluation.py``,
its progress shown as it goes, each result kept in the run's ``evals/history`` and listed on the
Evals tab) and render the 3-D rollout (``rbsl-lab render``); both run as subprocesses, never on
the UI loop.

The app builds this screen once and shows every run in it (:meth:`DetailScreen.show_run`):
composing and styling its widgets anew took longer than a key press may.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.events import Resize, ScreenResume
from textual.message import Message
from textual.screen import Screen
from textual.widgets import DataTable, Header, Static, TabbedContent, TabPane

from ..evaluation import HistoryEntry, read_history
from ..evaluation import label as eval_label
from ..launcher import log_path
from ..model import RunRow, format_elapsed
from ..widgets.chart import HLine, LineChart, Series
from ..widgets.footer import KeysFooter
from ..widgets.table import Table
from .compact import apply_compact
from .dialogs import EvalRequest, EvalScreen
from .runs import STATE_STYLES, progress_text

if TYPE_CHECKING:
    from ..app import RbslApp

LOG_LINES = 200


@dataclass
class Loaded(Message):
    """What the load worker read from the run directory."""

    points: list[dict[str, Any]] = field(default_factory=list)
    config: list[tuple[str, str, bool]] = field(default_factory=list)
    log: str = ""
    error: str | None = None
    algo: str = ""
    limit: float | None = None
    run_dir: Path | None = None
    history: list[HistoryEntry] = field(default_factory=list)


@dataclass
class ActionProgress(Message):
    """An evaluation went on: ``line`` is its progress (it replaces the text of ``pending``)."""

    line: str
    pending: Text


@dataclass
class ActionDone(Message):
    """An evaluation or a render finished (``text`` says what came out; it replaces ``pending``)."""

    text: Text
    pending: Text
    run_dir: Path


def read_log(root: Path, run_dir: Path, lines: int = LOG_LINES) -> str:
    """The tail of the log of the processes the app started for ``run_dir``, then its last metric lines."""
    parts = []
    log = log_path(root, run_dir)
    try:
        tail = log.read_text(errors="replace").splitlines()[-lines:]
        parts.append(f"── {log} (last {len(tail)} lines)\n" + "\n".join(tail))
    except OSError:
        parts.append("── no process log (the run was not started from this app)")
    try:
        metrics = (run_dir / "metrics.jsonl").read_text(errors="replace").splitlines()[-20:]
        shown = [format_metric_line(m) for m in metrics if m.strip()]
        parts.append(f"── {run_dir / 'metrics.jsonl'} (last {len(shown)} lines)\n" + "\n".join(shown))
    except OSError:
        pass
    return "\n\n".join(parts)


def format_metric_line(line: str) -> str:
    """One ``metrics.jsonl`` line as ``cycle N kind  name value ...`` (``eval/`` dropped)."""
    try:
        record = json.loads(line)
        head = f"cycle {record.pop('cycle'):>6} {record.pop('kind'):<5} updates {record.pop('updates', '-')}"
    except (ValueError, KeyError, AttributeError, TypeError):
        return line
    values = [f"{k.removeprefix('eval/')} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in record.items()]
    return head + "  " + "  ".join(values)


def load_run(root: Path, run_dir: Path) -> Loaded:
    """Read a run's curve, config (fields that differ from its preset marked) and log."""
    from rbsl_lab.algos.config import resolve_config
    from rbsl_lab.errors import RbslError
    from rbsl_lab.results import learning_curve
    from rbsl_lab.runs import read_config

    log = read_log(root, run_dir)
    history = read_history(run_dir)
    try:
        cfg = read_config(run_dir)
        points = learning_curve(run_dir)
    except (RbslError, OSError, ValueError, KeyError) as exc:
        return Loaded(log=log, error=str(exc), run_dir=run_dir, history=history)
    try:
        base = resolve_config(cfg.algo, cfg.task, cfg.mix, cfg.seed, cfg.preset, cfg.variant).to_dict()
    except RbslError:
        base = {}
    rows = [(k, json.dumps(v), base.get(k, v) != v) for k, v in cfg.to_dict().items()]
    return Loaded(points, rows, log, None, cfg.algo, cfg.cost_limit, run_dir, history)


class DetailScreen(Screen[None]):
    """One run, refreshed as it trains; built once, then shown for each run opened.

    Args:
        run_dir: The run to show first (or none yet: :meth:`show_run` names it).
    """

    CSS_PATH = "detail.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "app.pop_screen", "Back"),
        # backspace answers at once; a lone ESC waits ~0.1 s in Textual's input thread
        Binding("backspace", "app.pop_screen", "Back", show=False),
        Binding("1", "tab('curves')", "Curves", show=False),
        Binding("2", "tab('config')", "Config", show=False),
        Binding("3", "tab('log')", "Log", show=False),
        Binding("4", "tab('history')", "Evals", show=False),
        Binding("c", "cancel_run", "Cancel"),
        Binding("r", "resume_run", "Resume"),
        Binding("e", "evaluate", "Eval"),
        Binding("v", "render", "3-D"),
    ]

    def __init__(self, run_dir: Path | None = None) -> None:
        super().__init__()
        self.run_dir = run_dir
        self._row: RunRow | None = None
        self._loaded: Loaded | None = None
        #: Outcomes of evaluations and renders, by run (they outlive the screen showing another run).
        self._results: dict[Path, list[Text]] = {}
        self._results_text: Text | None = None
        #: Evaluations under way: their line in the results, what they do now, when they started.
        self._ticking: dict[int, tuple[Text, str, float]] = {}
        self._ready = False
        #: A theme change while this screen was off the stack: restyle it when it is shown next
        #: (Textual restyles only the screens on the stack).
        self._restyle = False

    @property
    def rbsl(self) -> RbslApp:
        """The app, typed."""
        return self.app  # type: ignore[return-value]

    def compose(self) -> ComposeResult:
        """Title line, then the three tabs."""
        yield Header()
        yield Static(id="runhead")
        with TabbedContent(initial="curves"):
            with TabPane("Curves (1)", id="curves"), Vertical():
                with Horizontal(id="charts"):
                    yield LineChart("success", (0.0, 1.0), id="shares")
                    yield LineChart("cost return", id="costs")
                yield Table(id="evals", cursor_type="row", zebra_stripes=True)
                yield Static(id="results")
            with TabPane("Config (2)", id="config"):
                yield Table(id="cfg", cursor_type="row", zebra_stripes=True)
            with TabPane("Log (3)", id="log"), VerticalScroll(id="logscroll"):
                yield Static(id="logtext", markup=False)
            with TabPane("Evals (4)", id="history"), Vertical():
                yield Table(id="hist", cursor_type="row", zebra_stripes=True)
                yield Static(id="histnote")
        yield KeysFooter()

    def on_mount(self) -> None:
        """Columns, the first read, and the title."""
        evals = self.query_one("#evals", DataTable)
        for label in ("eval", "cycle", "updates", "success", "progress", "cost ret", "pi_r share", "mean Q_C"):
            evals.add_column(label, key=label)
        hist = self.query_one("#hist", DataTable)
        for name in ("when", "evaluation", "checkpoint", "cycle", "success", "cost ret", "pi_r share", "limit Q_C"):
            hist.add_column(name, key=name)
        cfg = self.query_one("#cfg", DataTable)
        cfg.add_column("field", key="field")
        cfg.add_column("value", key="value")
        cfg.add_column("", key="mark")
        apply_compact(self, self.app.size.height)
        self.app.theme_changed_signal.subscribe(self, self._theme_changed)
        self._ready = True
        self.set_interval(1.0, self._tick)
        self.runs_updated(self.rbsl.rows)

    def _theme_changed(self, _theme: object) -> None:
        self._restyle = True

    def show_run(self, run_dir: Path) -> None:
        """Show ``run_dir`` from now on, as a newly built screen would: nothing of the last run stays.

        The curves tab in front, empty charts and tables until the load worker has read the run,
        the focus where a new screen puts it; called before the screen is pushed, so its first
        frame already names the new run.
        """
        self.run_dir = run_dir
        self._row = None
        self._loaded = None
        if not self._ready:  # still composing: on_mount shows it
            return
        self.query_one(TabbedContent).active = "curves"
        self.query_one("#shares", LineChart).set_data([])
        self.query_one("#costs", LineChart).set_data([])
        self.query_one("#evals", DataTable).clear()
        self.query_one("#cfg", DataTable).clear()
        self.query_one("#hist", DataTable).clear()
        self.query_one("#histnote", Static).update("")
        self.query_one("#logtext", Static).update("")
        self.query_one("#logscroll", VerticalScroll).scroll_home(animate=False, immediate=True)
        self._show_results()
        auto = self.app.AUTO_FOCUS if self.AUTO_FOCUS is None else self.AUTO_FOCUS
        first = next((w for w in self.query(auto) if w.focusable), None) if auto else None
        if self.focused is not first:  # where a new screen's focus goes (moving it restyles)
            self.set_focus(first, scroll_visible=False)
        apply_compact(self, self.app.size.height)  # the terminal may have been resized meanwhile
        self.runs_updated(self.rbsl.rows)

    def on_screen_resume(self, event: ScreenResume) -> None:
        """Shown again: unless the theme changed meanwhile, its styles are current (~20 ms saved).

        Textual restyles a pushed screen in case something changed while it was hidden. A theme
        change restyles only the screens on the stack, not this installed one while it is off
        the stack, so that restyle happens here when the theme changed; otherwise it is skipped,
        as Textual skips it when returning to a screen (popping the one above).
        """
        event.refresh_styles = event.refresh_styles and self._restyle
        self._restyle = False

    def on_resize(self, event: Resize) -> None:
        """Fewer evaluation rows on a small terminal, so the curves keep their height."""
        apply_compact(self, event.size.height)

    def runs_updated(self, rows: list[RunRow]) -> None:
        """Reload when the run's row changed (a new evaluation, another state)."""
        if self.run_dir is None or not self._ready:
            return
        row = next((r for r in rows if r.path == self.run_dir), None)
        if row != self._row or self._loaded is None:
            self._row = row
            self._read_run(self.run_dir)
        self._update_title()

    @work(thread=True, exclusive=True, group="load", exit_on_error=False)
    def _read_run(self, run_dir: Path) -> None:
        self.post_message(load_run(self.rbsl.root, run_dir))

    def _update_title(self) -> None:
        row = self._row
        title = self.query_one("#runhead", Static)
        if row is None:
            title.update(Text(f"{self.run_dir}: not found under the root", style="red"))
            return
        t = Text(row.key, style="bold")
        t.append(f"   {row.algo} · {row.task} · {row.mix} · seed {row.seed} · {row.preset} · {row.variant}   ")
        t.append(row.state, style=STATE_STYLES.get(row.state, "")).append("  ")
        t.append_text(progress_text(row)).append(f"  cycle {row.cycle}/{row.cycles}  {format_elapsed(row.elapsed)}")
        if row.error:
            t.append("\n" + row.error, style=STATE_STYLES.get(row.state, "red"))
        elif row.note:
            t.append("\n" + row.note, style="yellow")
        title.update(t)

    def on_loaded(self, message: Loaded) -> None:
        """Charts, evaluations, config and log from a fresh read (of the run shown now)."""
        if message.run_dir != self.run_dir:  # read for the run shown before
            return
        self._loaded = message
        pts = message.points
        xs = tuple(float(p["cycle"]) for p in pts)

        def ys(key: str) -> tuple[float, ...]:
            return tuple(float(p.get(key, 0.0)) for p in pts)

        shares = [
            Series("success", xs, ys("eval/success"), "green"),
            Series("progress", xs, ys("eval/goal_progress"), "blue"),
        ]
        if message.algo == "rbsl":
            shares.append(Series("pi_r share", xs, ys("eval/recovery_frac"), "magenta"))
        self.query_one("#shares", LineChart).set_data(shares)
        limit = [HLine(f"limit l={message.limit:g}", message.limit, "red")] if message.limit is not None else []
        self.query_one("#costs", LineChart).set_data(
            [Series("cost return", xs, ys("eval/cost_return"), "yellow")], limit
        )
        evals = self.query_one("#evals", DataTable)
        evals.clear()
        for p in pts:

            def f(key: str, fmt: str, p: dict[str, Any] = p) -> str:
                return fmt.format(p[key]) if key in p else "-"

            evals.add_row(
                p["kind"], str(p["cycle"]), str(p.get("updates", "-")), f("eval/success", "{:.3f}"),
                f("eval/goal_progress", "{:.3f}"), f("eval/cost_return", "{:.2f}"),
                f("eval/recovery_frac", "{:.3f}"), f("eval/q_c_mean", "{:.3f}"),
            )  # fmt: skip
        if evals.row_count:
            evals.move_cursor(row=evals.row_count - 1, animate=False)  # the latest evaluation in view
        cfg = self.query_one("#cfg", DataTable)
        cfg.clear()
        for name, value, changed in message.config:
            cfg.add_row(name, value, Text("--set", style="bold yellow") if changed else "")
        self.query_one("#logtext", Static).update(message.log)
        self._show_history(message.history)
        self._show_results()

    def _show_history(self, history: list[HistoryEntry]) -> None:
        """The Evals tab: every evaluation kept in the run's ``evals/history``, newest first."""
        table = self.query_one("#hist", DataTable)
        table.clear()
        bad = [h.error for h in history if h.error]
        for h in reversed(history):
            rec = h.record
            if rec is None:
                continue
            when = time.strftime("%Y-%m-%d %H:%M", time.localtime(rec.get("started", 0)))
            lim = rec.get("limit")
            q_c = f"{lim['q_c']:.3f}" if isinstance(lim, dict) and isinstance(lim.get("q_c"), float) else "-"
            for name in ("final", "best"):
                res = rec[name]

                def f(key: str, fmt: str, res: dict[str, Any] = res) -> str:
                    return fmt.format(res[key]) if isinstance(res.get(key), int | float) else "-"

                table.add_row(
                    when, eval_label(rec), name, str(res.get("cycle", "-")), f("eval/success", "{:.3f}"),
                    f("eval/cost_return", "{:.2f}"), f("eval/recovery_frac", "{:.3f}"), q_c,
                )  # fmt: skip
        n = len(history) - len(bad)
        note = Text(
            f"{n} evaluation{'s' * (n != 1)} kept in {self.run_dir / 'evals' / 'history' if self.run_dir else '-'}"
            if n
            else "no evaluations kept yet: press e to evaluate the run's checkpoints (at another limit)",
            style="dim",
        )
        for line in bad:
            note.append("\n" + line, style="red")
        self.query_one("#histnote", Static).update(note)

    def _show_results(self) -> None:
        """The run's last four evaluation or render outcomes, else its read error, else nothing."""
        results = self._results.get(self.run_dir, []) if self.run_dir is not None else []
        out = Text()
        if results:
            for i, r in enumerate(results[-4:]):
                out.append("\n" if i else "").append_text(r)
        elif self._loaded is not None and self._loaded.error:
            out = Text(self._loaded.error, style="red")
        if out != self._results_text:  # a new text may change the height: re-lay out only then
            self._results_text = out
            self.query_one("#results", Static).update(out)

    def action_tab(self, tab: str) -> None:
        """Show a tab."""
        self.query_one(TabbedContent).active = tab

    def action_cancel_run(self) -> None:
        """Cancel this run (after asking)."""
        if self._row is not None:
            self.rbsl.ask_cancel(self._row)

    def action_resume_run(self) -> None:
        """Resume this run."""
        if self._row is not None:
            self.rbsl.resume(self._row)

    def action_evaluate(self) -> None:
        """Ask for episodes and a limit, then run ``rbsl-lab eval`` in the background."""
        run_dir = self.run_dir
        if run_dir is None:
            return
        if not (run_dir / "checkpoints" / "latest.pt").exists():
            self.notify("no checkpoint yet: evaluate after the first periodic evaluation", severity="warning")
            return
        loaded = self._loaded
        limit = loaded.limit if loaded else None

        def chosen(req: EvalRequest | None) -> None:
            if req is not None:
                name = eval_label({"episodes": req.episodes, "limit_asked": req.limit, "no_recovery": req.no_recovery})
                note = Text(f"{name}: loading the checkpoints, 0s…", "yellow")
                self._ticking[id(note)] = (note, f"{name}: loading the checkpoints", time.monotonic())
                self._evaluate(run_dir, req, self._note(run_dir, note))

        self.app.push_screen(EvalScreen(limit, loaded is not None and loaded.algo == "rbsl"), chosen)

    def _note(self, run_dir: Path, text: Text) -> Text:
        self._results.setdefault(run_dir, []).append(text)
        self._show_results()
        self.action_tab("curves")
        return text

    @work(thread=True, group="actions", exit_on_error=False)
    def _evaluate(self, run_dir: Path, req: EvalRequest, pending: Text) -> None:
        """Run ``tui/evaluation.py`` in a process of its own; post its progress, then its outcome."""
        argv = [str(run_dir), "--episodes", str(req.episodes)]
        if req.limit is not None:
            argv += ["--limit", repr(req.limit)]
        if req.no_recovery:
            argv.append("--no-recovery")
        name = eval_label({"episodes": req.episodes, "limit_asked": req.limit, "no_recovery": req.no_recovery})
        result: dict[str, Any] | None = None
        errors = tempfile.TemporaryFile(mode="w+")  # a file, not a pipe: warnings cannot fill it and block
        proc = subprocess.Popen(
            [sys.executable, "-m", "rbsl_lab.tui.evaluation", *argv], stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=errors, text=True,
        )  # fmt: skip
        assert proc.stdout is not None
        for line in proc.stdout:
            try:
                msg = json.loads(line)
            except ValueError:
                continue
            if "progress" in msg:
                p = msg["progress"]
                step = 1 if p["checkpoint"] == "final" else 2
                line = f"{name}: {p['checkpoint']} checkpoint ({step} of 2), {p['done']}/{p['total']} episodes"
                self.post_message(ActionProgress(line, pending))
            elif "result" in msg:
                result = msg["result"]
        proc.wait()
        errors.seek(0)
        err = errors.read()
        errors.close()
        if proc.returncode != 0 or result is None:
            lines = [ln for ln in err.splitlines() if ln.strip()]
            why = lines[-1] if lines else f"exited with code {proc.returncode}"
            self.post_message(ActionDone(Text(f"{name}: {why}", style="red"), pending, run_dir))
            return
        text = Text(name + ":", style="bold")
        limit = result.get("limit")
        if limit is not None:
            text.append(
                f"\n  limit l = {limit['per_episode']:g} per episode = Q_C {limit['q_c']:.3f} ({limit['q_c_form']})"
            )
        for which in ("final", "best"):
            res = result[which]
            text.append(
                f"\n  {which} (cycle {res['cycle']}): success {res['eval/success']:.3f}  "
                f"cost return {res['eval/cost_return']:.2f}  pi_r share {res.get('eval/recovery_frac', 0.0):.3f}"
            )
        text.append("  (kept: Evals tab, 4)", style="dim")
        self.post_message(ActionDone(text, pending, run_dir))

    def on_action_progress(self, message: ActionProgress) -> None:
        """An evaluation's progress: its line in the results, updated in place."""
        hit = self._ticking.get(id(message.pending))
        if hit is not None:
            self._ticking[id(message.pending)] = (hit[0], message.line, hit[2])
        self._tick()

    def _tick(self) -> None:
        """Each evaluation under way says what it does and for how long (every second)."""
        if not self._ticking:
            return
        now = time.monotonic()
        for text, line, t0 in self._ticking.values():
            text.plain = f"{line}, {format_elapsed(now - t0)}…"
        self._results_text = None  # the same Text objects, changed: repaint
        self._show_results()

    def action_render(self) -> None:
        """Render the final evaluation's episodes 0 and 3 as a 3-D HTML page (``rbsl-lab render``)."""
        run_dir = self.run_dir
        if run_dir is not None:
            self._render_html(run_dir, self._note(run_dir, Text("rendering the 3-D rollout…", style="yellow")))

    @work(thread=True, group="actions", exit_on_error=False)
    def _render_html(self, run_dir: Path, pending: Text) -> None:
        out = run_dir / "renders" / "final.html"
        argv = ["render", str(run_dir), "--which", "final", "--episodes", "0,3", "--out", str(out), "--force"]
        proc = _cli(argv)  # --force: pressing v again renders the page anew
        if proc.returncode != 0:
            self.post_message(ActionDone(Text(f"render: {_last_line(proc)}", style="red"), pending, run_dir))
        else:
            written = Text(f"3-D rollout written: {out}  (open it in a browser)", style="green")
            self.post_message(ActionDone(written, pending, run_dir))

    def on_action_done(self, message: ActionDone) -> None:
        """Show an evaluation's or a render's outcome (kept with its run, shown when that run is)."""
        self._ticking.pop(id(message.pending), None)
        results = self._results.get(message.run_dir, [])
        self._results[message.run_dir] = [r for r in results if r is not message.pending] + [message.text]
        self._show_results()
        if message.run_dir == self.run_dir:
            self._read_run(message.run_dir)  # the Evals tab lists the evaluation just kept
        # named: the outcome of a run shown before may land while another one is shown
        self.notify(f"{message.run_dir.name}: {message.text.plain.splitlines()[0]}"[:200])


def _cli(argv: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", *argv], capture_output=True, text=True, check=False,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip


def _last_line(proc: subprocess.CompletedProcess[str]) -> str:
    lines = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
    return lines[-1] if lines else f"exited with code {proc.returncode}"
