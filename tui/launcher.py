"""The app's queue of runs: subprocesses of the same command line, at most ``limit`` at a time.

Pure Python (no Textual). Every run is ``python -m rbsl_lab.cli train ...`` (or ``train
--resume DIR``) in its own session (``start_new_session=True``), so it outlives the app; its
output goes to ``<root>/.rbsl-tui/logs/<run>.log``. The run writes its own directory, state
file included (``rbsl_lab.run_state``); the app only reads it. **Queued runs live only in the
app's memory**: quitting the app drops them (it says so first), nothing about them is on disk.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from rbsl_lab.run_state import RunLockedError, cancel_run, read_state

from .model import APP_DIR


@dataclass
class Job:
    """One queued or started run.

    Attributes:
        run_dir: Its run directory.
        argv: The command line after ``python -m rbsl_lab.cli``.
        kind: ``train`` or ``resume``.
        log: Where its output goes.
        proc: Its process once started.
        queued_at: When it was queued.
        started_at: When its process started.
        start_error: Why its process could not be started (its log folder cannot be written,
            the interpreter is missing), as one line.
    """

    run_dir: Path
    argv: list[str]
    kind: str
    log: Path
    proc: subprocess.Popen[bytes] | None = None
    queued_at: float = field(default_factory=time.time)
    started_at: float | None = None
    start_error: str | None = None

    @property
    def state(self) -> str:
        """``queued``, ``active`` or ``exited`` (also a job whose process could not start)."""
        if self.start_error is not None:
            return "exited"
        if self.proc is None:
            return "queued"
        return "active" if self.proc.poll() is None else "exited"

    def owns_run(self) -> bool:
        """Whether its process has taken its run directory, so SIGTERM ends the run ``cancelled``.

        A fresh run counts once its ``config.json`` is written too (the first thing it does under
        its SIGTERM handler); until then a SIGTERM would leave an empty or config-less directory.
        """
        if self.proc is None:
            return False
        st = read_state(self.run_dir)
        if st.state != "running" or st.pid != self.proc.pid:
            return False
        return self.kind != "train" or (self.run_dir / "config.json").exists()

    def error_line(self) -> str | None:
        """The last line of the log of a process that exited with an error (``None`` otherwise)."""
        if self.start_error is not None:
            return self.start_error
        if self.proc is None or self.proc.poll() in (None, 0):
            return None
        try:
            lines = [ln for ln in self.log.read_text(errors="replace").splitlines() if ln.strip()]
        except OSError:
            lines = []
        return lines[-1] if lines else f"exited with code {self.proc.returncode}"


def log_path(root: Path, run_dir: Path) -> Path:
    """The log file of a run the app starts (its path relative to the root, slashes as ``__``)."""
    rel = run_dir.relative_to(root) if run_dir.is_relative_to(root) else Path(run_dir.name)
    return root / APP_DIR / "logs" / (str(rel).replace(os.sep, "__") + ".log")


def default_limit() -> int:
    """The default number of runs at once: the machine's cores."""
    return os.cpu_count() or 1


class Launcher:
    """A FIFO queue of :class:`Job` s, started while fewer than ``limit`` runs are active.

    Args:
        root: The runs root (for the logs).
        limit: Runs at once (active runs the app did not start count too: see :meth:`pump`).
        data_dir: ``--data-dir`` passed to every training run (default: the shipped datasets).
    """

    def __init__(self, root: Path, limit: int | None = None, data_dir: Path | None = None) -> None:
        self.root = root
        self.limit = limit or default_limit()
        self.data_dir = data_dir
        self.jobs: list[Job] = []
        #: The interpreter that runs ``-m rbsl_lab.cli`` (tests put a slow-starting one here).
        self.python = sys.executable

    def submit(self, run_dir: Path, argv: list[str], kind: str) -> Job:
        """Queue a run (started by the next :meth:`pump` with a free slot)."""
        job = Job(run_dir, argv, kind, log_path(self.root, run_dir))
        self.jobs.append(job)
        return job

    def submit_resume(self, run_dir: Path) -> Job:
        """Queue ``rbsl-lab train --resume run_dir``."""
        argv = ["train", "--resume", str(run_dir)]
        if self.data_dir is not None:
            argv += ["--data-dir", str(self.data_dir)]
        return self.submit(run_dir, argv, "resume")

    def job_for(self, run_dir: Path) -> Job | None:
        """The latest job of ``run_dir``, if the app queued or started one."""
        for job in reversed(self.jobs):
            if job.run_dir == run_dir:
                return job
        return None

    def queued(self) -> list[Job]:
        """Jobs not started yet, in queue order."""
        return [j for j in self.jobs if j.proc is None and j.start_error is None]

    def active(self) -> list[Job]:
        """Jobs whose process is alive."""
        return [j for j in self.jobs if j.state == "active"]

    def pump(self, running_elsewhere: int = 0) -> list[Job]:
        """Start queued jobs while slots are free; returns those started.

        Args:
            running_elsewhere: Runs active under the root that the app did not start (another
                app, a sweep, an earlier session of this app); they take slots too.
        """
        started = []
        free = self.limit - len(self.active()) - running_elsewhere
        for job in self.queued():
            if free <= 0:
                break
            self.start(job)
            started.append(job)
            if job.start_error is None:
                free -= 1
        return started

    def start(self, job: Job) -> None:
        """Start ``job``'s process now (its output appended to its log).

        One that cannot start (the root cannot be written, the interpreter is missing) is
        recorded in ``job.start_error`` as one line: the job then counts as exited, failed.
        """
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        job.started_at = time.time()
        try:
            job.log.parent.mkdir(parents=True, exist_ok=True)
            with job.log.open("ab") as log:
                log.write(f"$ rbsl-lab {' '.join(job.argv)}\n".encode())
                log.flush()
                job.proc = subprocess.Popen(
                    [self.python, "-m", "rbsl_lab.cli", *job.argv],
                    stdin=subprocess.DEVNULL,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                    env=env,
                )
        except OSError as exc:
            where = exc.filename if exc.filename is not None else job.log
            job.start_error = f"cannot start the run: {where}: {exc.strerror or type(exc).__name__}"

    def stop_when_owned(
        self, jobs: list[Job], timeout: float, give_up: threading.Event | None = None, poll: float = 0.05
    ) -> list[Job]:
        """Stop just-started jobs properly: SIGTERM each once it owns its run directory.

        A process still importing has not written its state file; a SIGTERM then would kill it
        with nothing recorded. So each one is waited for (it then ends ``cancelled``, resumable);
        one that has not taken its directory after ``timeout`` seconds, or when ``give_up`` is
        set, gets SIGTERM to its process group as it is.

        Returns:
            The jobs stopped before they owned their run (they leave no state behind).
        """
        deadline = time.monotonic() + timeout
        pending = [j for j in jobs if j.state == "active"]
        while pending and time.monotonic() < deadline and not (give_up is not None and give_up.is_set()):
            for job in list(pending):
                if job.state != "active":
                    pending.remove(job)  # it exited by itself (an error: its log says why)
                elif job.owns_run():
                    try:
                        cancel_run(job.run_dir)
                    except RunLockedError:
                        continue  # it ended meanwhile: the next look sees it exited
                    pending.remove(job)
            time.sleep(poll)
        for job in pending:
            if job.proc is not None and job.state == "active":
                os.killpg(job.proc.pid, signal.SIGTERM)
        return pending

    def drop_queued(self, run_dir: Path) -> bool:
        """Remove ``run_dir``'s queued job; whether there was one."""
        for job in self.queued():
            if job.run_dir == run_dir:
                self.jobs.remove(job)
                return True
        return False

    def reap(self) -> None:
        """Collect exited processes (no zombies; their jobs stay, for their error lines)."""
        for job in self.jobs:
            if job.proc is not None:
                job.proc.poll()
