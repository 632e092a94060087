"""A run's screen: live curves with the limit line, its evaluations, resolved config and log.

Actions: cancel, resume, evaluate (``rbsl-lab eval``, with another limit) and render the 3-D
rollout (``rbsl-lab render``); both commands run as subprocesses, never on the UI loop.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.events import Resize
from textual.message import Message
from textual.screen import Screen
from textual.widgets import DataTable, Footer, Header, Static, TabbedContent, TabPane

from ..launcher import log_path
from ..model import RunRow, format_elapsed
from ..widgets.chart import HLine, LineChart, Series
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


@dataclass
class ActionDone(Message):
    """An evaluation or a render finished (``text`` says what came out; it replaces ``pending``)."""

    text: Text
    pending: Text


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
    try:
        cfg = read_config(run_dir)
        points = learning_curve(run_dir)
    except (RbslError, OSError, ValueError, KeyError) as exc:
        return Loaded(log=log, error=str(exc))
    try:
        base = resolve_config(cfg.algo, cfg.task, cfg.mix, cfg.seed, cfg.preset, cfg.variant).to_dict()
    except RbslError:
        base = {}
    rows = [(k, json.dumps(v), base.get(k, v) != v) for k, v in cfg.to_dict().items()]
    return Loaded(points, rows, log, None, cfg.algo, cfg.cost_limit)


class DetailScreen(Screen[None]):
    """One run, refreshed as it trains."""

    CSS_PATH = "detail.tcss"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape", "app.pop_screen", "Back"),
        Binding("1", "tab('curves')", "Curves", show=False),
        Binding("2", "tab('config')", "Config", show=False),
        Binding("3", "tab('log')", "Log", show=False),
        Binding("c", "cancel_run", "Cancel"),
        Binding("r", "resume_run", "Resume"),
        Binding("e", "evaluate", "Eval"),
        Binding("v", "render", "3-D"),
    ]

    def __init__(self, run_dir: Path) -> None:
        super().__init__()
        self.run_dir = run_dir
        self._row: RunRow | None = None
        self._loaded: Loaded | None = None
        self._results: list[Text] = []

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
                yield DataTable(id="evals", cursor_type="row", zebra_stripes=True)
                yield Static(id="results")
            with TabPane("Config (2)", id="config"):
                yield DataTable(id="cfg", cursor_type="row", zebra_stripes=True)
            with TabPane("Log (3)", id="log"), VerticalScroll(id="logscroll"):
                yield Static(id="logtext", markup=False)
        yield Footer()

    def on_mount(self) -> None:
        """Columns, the first read, and the title."""
        evals = self.query_one("#evals", DataTable)
        for label in ("eval", "cycle", "updates", "success", "progress", "cost ret", "pi_r share", "mean Q_C"):
            evals.add_column(label, key=label)
        cfg = self.query_one("#cfg", DataTable)
        cfg.add_column("field", key="field")
        cfg.add_column("value", key="value")
        cfg.add_column("", key="mark")
        apply_compact(self, self.app.size.height)
        self.runs_updated(self.rbsl.rows)

    def on_resize(self, event: Resize) -> None:
        """Fewer evaluation rows on a small terminal, so the curves keep their height."""
        apply_compact(self, event.size.height)

    def runs_updated(self, rows: list[RunRow]) -> None:
        """Reload when the run's row changed (a new evaluation, another state)."""
        row = next((r for r in rows if r.path == self.run_dir), None)
        if row != self._row or self._loaded is None:
            self._row = row
            self._read_run()
        self._update_title()

    @work(thread=True, exclusive=True, group="load", exit_on_error=False)
    def _read_run(self) -> None:
        self.post_message(load_run(self.rbsl.root, self.run_dir))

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
        title.update(t)

    def on_loaded(self, message: Loaded) -> None:
        """Charts, evaluations, config and log from a fresh read."""
        self._loaded = message
        if message.error:
            self.query_one("#results", Static).update(Text(message.error, style="red"))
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
        self._show_results()

    def _show_results(self) -> None:
        if self._results:
            out = Text()
            for i, r in enumerate(self._results[-4:]):
                out.append("\n" if i else "").append_text(r)
            self.query_one("#results", Static).update(out)

    def action_tab(self, tab: str) -> None:
        """Show a tab."""
        self.query_one(TabbedContent).active = tab

    def action_cancel_run(self) -> None:
        """Cancel this run."""
        if self._row is not None:
            self.rbsl.cancel(self._row)

    def action_resume_run(self) -> None:
        """Resume this run."""
        if self._row is not None:
            self.rbsl.resume(self._row)

    def action_evaluate(self) -> None:
        """Ask for episodes and a limit, then run ``rbsl-lab eval`` in the background."""
        if not (self.run_dir / "checkpoints" / "latest.pt").exists():
            self.notify("no checkpoint yet: evaluate after the first periodic evaluation", severity="warning")
            return
        loaded = self._loaded
        limit = loaded.limit if loaded else None

        def chosen(req: EvalRequest | None) -> None:
            if req is not None:
                self._evaluate(req, self._note(Text(f"evaluating {req.episodes} episodes per checkpoint…", "yellow")))

        self.app.push_screen(EvalScreen(limit, loaded is not None and loaded.algo == "rbsl"), chosen)

    def _note(self, text: Text) -> Text:
        self._results.append(text)
        self._show_results()
        self.action_tab("curves")
        return text

    @work(thread=True, group="actions", exit_on_error=False)
    def _evaluate(self, req: EvalRequest, pending: Text) -> None:
        argv = ["eval", str(self.run_dir), "--episodes", str(req.episodes), "--json"]
        if req.limit is not None:
            argv += ["--limit", f"{req.limit:g}"]
        if req.no_recovery:
            argv.append("--no-recovery")
        proc = _cli(argv)
        label = f"eval {req.episodes} ep" + (f", l={req.limit:g}" if req.limit is not None else "")
        label += ", pi_g only" if req.no_recovery else ""
        if proc.returncode != 0:
            self.post_message(ActionDone(Text(f"{label}: {_last_line(proc)}", style="red"), pending))
            return
        results = json.loads(proc.stdout)
        text = Text(label + ":", style="bold")
        limit = results.get("limit")
        if limit is not None:
            text.append(
                f"\n  limit l = {limit['per_episode']:g} per episode = Q_C {limit['q_c']:.3f} ({limit['q_c_form']})"
            )
        for name in ("final", "best"):
            res = results[name]
            text.append(
                f"\n  {name} (cycle {res['cycle']}): success {res['eval/success']:.3f}  "
                f"cost return {res['eval/cost_return']:.2f}  pi_r share {res.get('eval/recovery_frac', 0.0):.3f}"
            )
        self.post_message(ActionDone(text, pending))

    def action_render(self) -> None:
        """Render the final evaluation's episodes 0 and 3 as a 3-D HTML page (``rbsl-lab render``)."""
        self._render_html(self._note(Text("rendering the 3-D rollout…", style="yellow")))

    @work(thread=True, group="actions", exit_on_error=False)
    def _render_html(self, pending: Text) -> None:
        out = self.run_dir / "renders" / "final.html"
        argv = ["render", str(self.run_dir), "--which", "final", "--episodes", "0,3", "--out", str(out), "--force"]
        proc = _cli(argv)  # --force: pressing v again renders the page anew
        if proc.returncode != 0:
            self.post_message(ActionDone(Text(f"render: {_last_line(proc)}", style="red"), pending))
        else:
            written = Text(f"3-D rollout written: {out}  (open it in a browser)", style="green")
            self.post_message(ActionDone(written, pending))

    def on_action_done(self, message: ActionDone) -> None:
        """Show an evaluation's or a render's outcome."""
        self._results = [r for r in self._results if r is not message.pending] + [message.text]
        self._show_results()
        self.notify(message.text.plain.splitlines()[0][:200])


def _cli(argv: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", *argv], capture_output=True, text=True, check=False,
        stdin=subprocess.DEVNULL,
    )  # fmt: skip


def _last_line(proc: subprocess.CompletedProcess[str]) -> str:
    lines = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
    return lines[-1] if lines else f"exited with code {proc.returncode}"
