"""A run directory's state file: who writes the run, whether it is alive, how it ended.

``rbsl-lab train`` (fresh or ``--resume``) holds ``<run_dir>/status.json`` while it works on a
run. The file is the run directory's single-writer lock and its heartbeat at once::

    {"state": "running", "pid": 4242, "pid_start": 1234567, "host": "box", "command": "train",
     "started": 1765800000.0, "heartbeat": 1765800042.5, "cycle": 12, "cycles": 150,
     "elapsed_before": 0.0, "ended": null, "error": null}

- **Claiming** happens under an exclusive ``flock`` on ``<run_dir>/.status.lock`` (held only
  for the claim's read-decide-write; the kernel drops it if the claimant dies, so it never goes
  stale): of two claimants exactly one wins. A file left by an owner that ended (any terminal
  state) or died (its process is gone, or its pid now belongs to a process started at another
  time) is replaced; a live owner makes the claim fail with :class:`RunLockedError` (one line,
  exit code 2 on the command line). A fresh run (``train --out``) checks under its claim that
  no other writer put a run in the directory meanwhile (:class:`RunExistsError`).
- **Heartbeat**: the owner rewrites the file (temp + rename, so readers never see half of it)
  every few seconds from a daemon thread and after training cycles, with the current cycle.
- **Ending** writes a terminal state: ``done``, ``failed`` (with the error's one-line text),
  ``cancelled`` (SIGTERM: the run stops between two statements and stays resumable) or
  ``interrupted`` (Ctrl-C). A SIGKILL or a crash of the machine writes nothing: the file still
  says ``running`` but its owner is gone, and :func:`read_state` reports ``interrupted``.

:func:`read_state` derives a run's state from its directory alone, so the command line,
sweeps, the terminal app and notebooks agree: ``running``, ``done``, ``failed``, ``cancelled``,
``interrupted`` (owner gone without finishing; resume it), or ``unreadable`` (a directory whose
files do not parse). A run with a ``summary.json`` is ``done`` whatever its state file says: the
summary is its last write. Runs that a front end has queued but not started are not on disk: queues
belong to the front end that holds them.

This module is light (no torch): front ends read many run directories with it.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

from rbsl_lab.errors import RbslError

STATUS_FILE = "status.json"
#: The claimants' mutex beside it (empty; only its flock matters).
CLAIM_LOCK = ".status.lock"
#: Every state :func:`read_state` reports.
STATES: tuple[str, ...] = ("running", "done", "failed", "cancelled", "interrupted", "unreadable")
#: States after which a run can be resumed.
RESUMABLE: tuple[str, ...] = ("cancelled", "interrupted", "failed")
#: Seconds between heartbeats of a live owner.
HEARTBEAT_SECONDS = 5.0
#: An owner on another host whose heartbeat is older than this is taken for dead.
STALE_SECONDS = 120.0


class RunLockedError(RbslError, RuntimeError):
    """Another live process owns the run directory."""


class RunExistsError(RbslError, FileExistsError):
    """A fresh run was asked for in a directory that another writer filled meanwhile."""


class RunCancelled(KeyboardInterrupt):
    """Raised in the owner when it receives SIGTERM; its run ends as ``cancelled``, resumable."""


@dataclass(frozen=True)
class RunState:
    """What a run directory says about its run.

    Attributes:
        state: One of :data:`STATES`.
        cycle: The last cycle the owner reported (0 if unknown).
        cycles: The run's total cycles (0 if unknown).
        pid: The owner's process id (``None`` without a state file).
        error: The one-line error of a ``failed`` or ``unreadable`` run.
        started: When the current (or last) session started, seconds since the epoch.
        heartbeat: The owner's last sign of life, seconds since the epoch.
        elapsed: Seconds spent in all sessions so far (the current one up to its heartbeat).
        record: The raw state file (empty without one).
    """

    state: str
    cycle: int = 0
    cycles: int = 0
    pid: int | None = None
    error: str | None = None
    started: float | None = None
    heartbeat: float | None = None
    elapsed: float = 0.0
    record: dict[str, Any] = field(default_factory=dict)

    @property
    def progress(self) -> float:
        """Share of the cycles done, in [0, 1] (1 for a finished run)."""
        if self.state == "done":
            return 1.0
        return min(1.0, self.cycle / self.cycles) if self.cycles else 0.0


def process_start_time(pid: int) -> int | None:
    """The start time of process ``pid`` (clock ticks since boot), ``None`` if it is gone.

    Read from ``/proc/<pid>/stat`` (Linux); a zombie (exited, not yet reaped) counts as gone.
    Where ``/proc`` does not exist, a live pid returns ``0`` (start times are then not compared).
    """
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        if Path("/proc/self/stat").exists():
            return None
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return None
        except PermissionError:
            return 0
        return 0
    except OSError:
        return None
    # the command name (field 2) is in parentheses and may hold spaces: split after it
    rest = text[text.rindex(")") + 2 :].split()
    if rest[0] in ("Z", "X"):
        return None
    return int(rest[19])  # field 22, starttime


def owner_alive(record: dict[str, Any], now: float | None = None) -> bool:
    """Whether the process a state file names is still the one that wrote it."""
    pid, start = record.get("pid"), record.get("pid_start")
    if not isinstance(pid, int):
        return False
    if record.get("host") not in (None, socket.gethostname()):
        beat = record.get("heartbeat")
        return isinstance(beat, int | float) and (now or time.time()) - beat < STALE_SECONDS
    current = process_start_time(pid)
    if current is None:
        return False
    return current == 0 or start in (None, 0) or current == start


def _read_record(path: Path) -> dict[str, Any]:
    data = json.loads(path.read_text())
    if not isinstance(data, dict) or data.get("state") not in STATES:
        raise ValueError("not a state record")
    return data


def read_state(run_dir: Path, now: float | None = None) -> RunState:
    """The state of the run in ``run_dir``, from the directory alone.

    A run directory written before state files existed is ``done`` with a ``summary.json`` and
    ``interrupted`` without one.

    Args:
        run_dir: A run directory.
        now: The current time (seconds since the epoch; default: now).
    """
    now = time.time() if now is None else now
    path = run_dir / STATUS_FILE
    try:
        record = _read_record(path)
    except FileNotFoundError:
        if (run_dir / "summary.json").exists():
            return RunState("done")
        if (run_dir / "config.json").exists():
            return RunState("interrupted")
        return RunState("unreadable", error=f"{run_dir}: not a run directory (no config.json)")
    except (OSError, ValueError) as exc:
        return RunState("unreadable", error=f"{path}: unreadable ({type(exc).__name__})")
    state = str(record["state"])
    if state == "running" and not owner_alive(record, now):
        state = "interrupted"
    if state in RESUMABLE and (run_dir / "summary.json").exists():
        # the summary is a run's last write: its owner died (or was stopped) after it, before
        # recording ``done``; the run is complete (``train --resume`` refuses it as such)
        state = "done"
    started, beat = record.get("started"), record.get("heartbeat")
    return RunState(
        state=state,
        cycle=int(record.get("cycle") or 0),
        cycles=int(record.get("cycles") or 0),
        pid=record.get("pid") if isinstance(record.get("pid"), int) else None,
        error=None if state == "done" else record.get("error"),
        started=started if isinstance(started, int | float) else None,
        heartbeat=beat if isinstance(beat, int | float) else None,
        elapsed=_elapsed(record, now if state == "running" else None),
        record=record,
    )


def _elapsed(record: dict[str, Any], now: float | None) -> float:
    """Seconds of every session a state record covers.

    The earlier sessions, then the last one up to ``now`` (a live owner) or to its end (or its
    last heartbeat, for an owner that died).
    """
    total = float(record.get("elapsed_before") or 0.0)
    started = record.get("started")
    if isinstance(started, int | float):
        end = now if now is not None else record.get("ended") or record.get("heartbeat") or started
        total += max(0.0, float(end) - float(started))
    return total


def ensure_free(run_dir: Path) -> None:
    """Fail fast if a live process owns ``run_dir`` (the claim in :func:`own_run` decides).

    Raises:
        RunLockedError: A live process owns the run.
    """
    try:
        old = _read_record(run_dir / STATUS_FILE)
    except (OSError, ValueError):
        return
    if old["state"] == "running" and owner_alive(old):
        raise RunLockedError(_locked_message(run_dir, old))


def _locked_message(run_dir: Path, old: dict[str, Any]) -> str:
    return (
        f"{run_dir}: in use by process {old.get('pid')} on {old.get('host')} "
        f"(cycle {old.get('cycle')} of {old.get('cycles')}); wait for it or cancel it"
    )


def _write_atomic(path: Path, record: dict[str, Any]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    os.replace(tmp, path)


def error_line(exc: BaseException) -> str:
    """An exception as one line: ``Type: message`` (the message's first line)."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


class RunOwner:
    """The live owner of a run directory's state file (made by :func:`own_run`).

    Call :meth:`beat` with the current cycle as the run goes (cheap: it writes at most twice a
    second); a daemon thread beats every :data:`HEARTBEAT_SECONDS` in between.
    """

    def __init__(self, path: Path, record: dict[str, Any]) -> None:
        self.path = path
        self.record = record
        self._lock = threading.Lock()
        self._last = 0.0
        self._stop = threading.Event()
        self.cancel_requested = False
        self._thread = threading.Thread(target=self._beat_forever, name="rbsl-heartbeat", daemon=True)

    def _write(self) -> None:
        with self._lock:
            self.record["heartbeat"] = time.time()
            self._last = time.monotonic()
            _write_atomic(self.path, self.record)

    def _beat_forever(self) -> None:
        while not self._stop.wait(HEARTBEAT_SECONDS):
            if self.record["state"] == "running":
                with contextlib.suppress(OSError):
                    self._write()

    def beat(self, cycle: int) -> None:
        """Record that ``cycle`` is done (written now if the last write is over 0.5 s old).

        Raises:
            RunCancelled: SIGTERM came earlier and something swallowed its exception.
        """
        if self.cancel_requested:
            raise RunCancelled("cancelled by SIGTERM")
        self.record["cycle"] = cycle
        if time.monotonic() - self._last >= 0.5:
            self._write()

    def wrap(self, on_cycle: Callable[[int, dict[str, float]], None] | None) -> Callable[[int, dict[str, float]], None]:
        """An ``on_cycle(cycle, metrics)`` callback that beats, then calls ``on_cycle`` (if any)."""

        def callback(cycle: int, metrics: dict[str, float]) -> None:
            self.beat(cycle)
            if on_cycle is not None:
                on_cycle(cycle, metrics)

        return callback

    def end(self, state: str, error: str | None = None) -> None:
        """Write the terminal ``state`` and stop the heartbeat."""
        self._stop.set()
        with self._lock:
            self.record.update(state=state, error=error, ended=time.time())
        self._write()


@contextlib.contextmanager
def _claim_mutex(run_dir: Path) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``<run_dir>/.status.lock`` for a claim's read-decide-write.

    The kernel drops the lock when its holder exits (SIGKILL included), so it never goes stale;
    it serialises claimants only (readers and the owner's heartbeat never take it).
    """
    try:
        import fcntl
    except ImportError:  # no flock (Windows): claims rely on the state file alone
        yield
        return
    fd = os.open(run_dir / CLAIM_LOCK, os.O_CREAT | os.O_RDWR, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _claim(path: Path, record: dict[str, Any]) -> dict[str, Any] | None:
    """Write ``record`` to the state file ``path`` unless a live process owns it.

    Under :func:`_claim_mutex`: read the current file; a live owner refuses the claim
    (:class:`RunLockedError`); an ended or dead owner's file (or an unreadable one) is replaced,
    its time carried over into ``elapsed_before``; no file: ours is written. The write is
    atomic (temp + rename), so readers see the old record or ours, never half of one.

    Args:
        path: The state file.
        record: What to write.

    Returns:
        The record replaced (``None`` if there was none), so a failed precheck can put it back.
    """
    with _claim_mutex(path.parent):
        try:
            old: dict[str, Any] | None = _read_record(path)
        except FileNotFoundError:
            old = None
        except (OSError, ValueError):
            old = {"state": "unreadable"}
        if old is not None:
            if old["state"] == "running" and owner_alive(old):
                raise RunLockedError(_locked_message(path.parent, old))
            record["elapsed_before"] = _elapsed(old, None)
        _write_atomic(path, record)
    return old if old is not None and old["state"] != "unreadable" else None


def _release(path: Path, old: dict[str, Any] | None) -> None:
    """Undo a claim: put the record taken over back (or remove ours if there was none)."""
    if old is None:
        path.unlink(missing_ok=True)
    else:
        _write_atomic(path, old)


@contextlib.contextmanager
def own_run(
    run_dir: Path,
    cycles: int,
    command: str,
    start_cycle: int = 0,
    precheck: Callable[[dict[str, Any] | None], None] | None = None,
) -> Iterator[RunOwner]:
    """Own ``run_dir`` for the block: claim its state file, beat, and record how the block ended.

    In the main thread, SIGTERM raises :class:`RunCancelled` in the block for its duration (the
    run ends ``cancelled``, resumable from its last checkpoint, also when code on the way turned
    that exception into another one); the previous handler comes back afterwards.
    ``KeyboardInterrupt`` ends it ``interrupted``, any other exception ``failed`` with the
    exception's one-line text; both are re-raised.

    Args:
        run_dir: The run directory (must exist).
        cycles: The run's total cycles.
        command: ``train`` or ``resume``.
        start_cycle: The cycle the block starts from.
        precheck: Called once the claim is held, before the block, with the state record the
            claim replaced (``None``: there was none); if it raises, the claim is undone (the
            previous state file comes back) and the exception propagates, so a check that
            another writer may have made stale is repeated under the lock.

    Raises:
        RunLockedError: A live process owns the run.
    """
    now = time.time()
    pid = os.getpid()
    record: dict[str, Any] = {
        "state": "running",
        "pid": pid,
        "pid_start": process_start_time(pid),
        "host": socket.gethostname(),
        "command": command,
        "started": now,
        "heartbeat": now,
        "cycle": start_cycle,
        "cycles": cycles,
        "elapsed_before": 0.0,
        "ended": None,
        "error": None,
    }
    path = run_dir / STATUS_FILE
    taken = _claim(path, record)
    if precheck is not None:
        try:
            precheck(taken)
        except BaseException:
            _release(path, taken)
            raise
    owner = RunOwner(path, record)
    previous: Callable[[int, FrameType | None], Any] | int | None = None
    in_main = threading.current_thread() is threading.main_thread()

    def on_sigterm(signum: int, frame: FrameType | None) -> None:
        owner.cancel_requested = True  # raised again at the next cycle if this one is swallowed
        raise RunCancelled("cancelled by SIGTERM")

    if in_main:
        previous = signal.signal(signal.SIGTERM, on_sigterm)
    owner._thread.start()
    try:
        yield owner
    except RunCancelled:
        owner.end("cancelled", "cancelled (SIGTERM)")
        raise
    except KeyboardInterrupt as exc:
        owner.end("interrupted", error_line(exc) if str(exc) else "interrupted")
        raise
    except BaseException as exc:
        if owner.cancel_requested:
            # SIGTERM's exception came out as another one: raised inside an extension module's
            # import (mujoco's reads "ImportError: initialization failed") or wrapped by C code
            owner.end("cancelled", "cancelled (SIGTERM)")
            raise RunCancelled("cancelled by SIGTERM") from exc
        owner.end("failed", error_line(exc))
        raise
    else:
        owner.end("done")
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def cancel_run(run_dir: Path) -> int:
    """Send SIGTERM to the live owner of ``run_dir`` (it records ``cancelled``); returns its pid.

    The pid is signalled only if it is still the process that wrote the state file (same start
    time), never a process that reused the pid.

    Raises:
        RunLockedError: The run has no live owner on this host.
    """
    try:
        record = _read_record(run_dir / STATUS_FILE)
    except (OSError, ValueError):
        raise RunLockedError(f"{run_dir}: no running owner to cancel") from None
    if record["state"] != "running" or not owner_alive(record) or record.get("host") != socket.gethostname():
        raise RunLockedError(f"{run_dir}: no running owner to cancel (state {read_state(run_dir).state})")
    pid = int(record["pid"])
    os.kill(pid, signal.SIGTERM)
    return pid
