"""Process pools whose workers live and die with their parent, and stop when it is interrupted.

Sweeps and parallel collections run their work on :func:`tied_pool`, a ``spawn``
:class:`~concurrent.futures.ProcessPoolExecutor` whose workers

* **die with the parent**, SIGKILL included: on Linux the kernel sends them SIGKILL when the
  parent exits (``prctl(PR_SET_PDEATHSIG)``), and a watchdog thread in each worker does the
  same wherever that is missing (it sees the worker re-parented). A run a worker was training
  then reads ``interrupted`` (its owner is gone) and resumes exactly;
* **ignore SIGINT**: Ctrl-C in a terminal reaches the whole process group, but only the parent
  acts on it, through :func:`stop_pool`. A worker is born with SIGINT and SIGTERM blocked (it
  inherits the signal mask of the thread that spawns it, :func:`signals_held`) and unblocks them
  only in :func:`init_worker`, once SIGINT is ignored and its SIGTERM handler is in place: a
  Ctrl-C or a stop that reaches a worker still starting up neither prints a traceback from its
  bootstrap nor kills it (which would break the pool, and Python 3.11's executor then raises
  ``InvalidStateError`` in its manager thread for the futures already cancelled);
* **stop on SIGTERM** while they work on a task (:class:`~rbsl_lab.run_state.RunCancelled` is
  raised in it: a training run ends ``cancelled``, resumable) and ignore it between tasks;
* **start no new task** once the pool's stop event is set (:class:`NotStarted`).

:func:`stop_pool` is what the parent does on Ctrl-C or SIGTERM: set the stop event, cancel the
queued futures, send SIGTERM to the workers, wait for the running tasks to end.
"""

from __future__ import annotations

import concurrent.futures.process as cf_process
import contextlib
import multiprocessing as mp
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, wait
from types import FrameType
from typing import Any, TypeVar

from rbsl_lab.run_state import RunCancelled

T = TypeVar("T")

_PR_SET_PDEATHSIG = 1
#: The signals held back while workers are born and the pool's bookkeeping changes.
HELD_SIGNALS: frozenset[int] = frozenset({signal.SIGINT, signal.SIGTERM})
#: Seconds between the watchdog's looks at the worker's parent.
WATCH_SECONDS = 0.5

_busy = False
_stop: Any = None


class NotStarted(Exception):
    """A task that a stopping pool handed to a worker; it was not started."""


def _die_with_parent() -> None:
    """Ask the kernel to SIGKILL this process when its parent exits (Linux; silently skipped elsewhere)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _watch_parent(ppid: int) -> None:
    while True:
        time.sleep(WATCH_SECONDS)
        if os.getppid() != ppid:  # re-parented: the parent is gone
            os.kill(os.getpid(), signal.SIGKILL)


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    if _busy:
        raise RunCancelled("cancelled by SIGTERM")


def init_worker(ppid: int, stop: Any) -> None:
    """A pool worker's initializer (see the module docstring).

    Args:
        ppid: The parent's pid (the worker exits at once if it is already gone).
        stop: The pool's stop event (a ``multiprocessing`` Event).
    """
    global _stop
    _die_with_parent()
    if os.getppid() != ppid:
        os._exit(1)
    _stop = stop
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C held since birth is discarded here
    signal.signal(signal.SIGTERM, _on_sigterm)  # a stop held since birth finds no task: ignored
    signal.pthread_sigmask(signal.SIG_UNBLOCK, HELD_SIGNALS)
    threading.Thread(target=_watch_parent, args=(ppid,), name="rbsl-parent-watch", daemon=True).start()


def call(fn: Callable[..., T], *args: Any) -> T:
    """Run ``fn(*args)`` in a worker as a task that SIGTERM cancels; refuse it once the pool stops.

    Raises:
        NotStarted: the pool's stop event is set.
    """
    global _busy
    _busy = True  # first: a SIGTERM from here on cancels the task; before, the stop event does
    try:
        if _stop is not None and _stop.is_set():
            raise NotStarted("not started: the pool was stopping")
        return fn(*args)
    finally:
        _busy = False


class _ManagerThread(cf_process._ExecutorManagerThread):
    """The executor's manager thread, minus Python 3.11's error on a broken pool's cancelled futures.

    When a worker dies abruptly (here: killed after :func:`stop_pool`'s grace period), the
    thread marks every pending future failed; a future already cancelled refuses that with
    ``InvalidStateError``, which 3.11 lets escape the thread as a traceback (3.12 ignores it).
    Cancelled futures are dropped first; :func:`stop_pool` cancels nothing while this runs.
    """

    def terminate_broken(self, cause: Any) -> None:
        for work_id, item in list(self.pending_work_items.items()):
            if item.future.cancelled():
                del self.pending_work_items[work_id]
        super().terminate_broken(cause)


class TiedPool(ProcessPoolExecutor):
    """A ``spawn`` process pool whose workers are tied to this process (module docstring).

    Args:
        workers: Worker processes.
    """

    def __init__(self, workers: int) -> None:
        ctx = mp.get_context("spawn")
        self.stop_event = ctx.Event()
        super().__init__(
            max_workers=workers, mp_context=ctx, initializer=init_worker, initargs=(os.getpid(), self.stop_event)
        )

    def submit_task(self, fn: Callable[..., T], *args: Any) -> Future[T]:
        """Submit ``fn(*args)`` through :func:`call` (cancelled by SIGTERM, refused once stopping).

        The submission runs under :func:`signals_held`: the worker it may spawn starts with
        SIGINT and SIGTERM blocked, and a Ctrl-C cannot cut the executor's bookkeeping in half
        (a work item registered but never queued would hang its shutdown).
        """
        with signals_held():
            return self.submit(call, fn, *args)

    def _start_executor_manager_thread(self) -> None:
        # The base class's, with the manager thread above (spawn context: no processes to fork first).
        if self._executor_manager_thread is None:
            self._executor_manager_thread = _ManagerThread(self)
            self._executor_manager_thread.start()
            cf_process._threads_wakeups[self._executor_manager_thread] = self._executor_manager_thread_wakeup

    def worker_pids(self) -> list[int]:
        """The pids of the live worker processes."""
        procs = getattr(self, "_processes", None) or {}
        return [p.pid for p in list(procs.values()) if p.is_alive() and p.pid is not None]


def tied_pool(workers: int) -> TiedPool:
    """A :class:`TiedPool` of ``workers`` processes."""
    return TiedPool(workers)


def stop_pool(pool: TiedPool, futures: Iterable[Future[Any]], grace: float = 120.0) -> None:
    """Stop a pool's work: no new task, queued ones cancelled, running ones sent SIGTERM.

    Returns once every future is done (running tasks end as their SIGTERM makes them: a
    training run records ``cancelled``), or after ``grace`` seconds, when the workers still
    alive are killed. SIGINT is ignored meanwhile, so a second Ctrl-C cannot cut the clean-up.

    Args:
        pool: The pool.
        futures: Its futures.
        grace: Seconds to wait for the running tasks.
    """
    futures = list(futures)
    with _no_sigint():
        pool.stop_event.set()
        for fut in futures:
            fut.cancel()
        for pid in pool.worker_pids():
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
        _, not_done = wait(futures, timeout=grace)
        if not_done:
            for pid in pool.worker_pids():
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)
        pool.shutdown(wait=True)  # everything cancellable is cancelled: none races the manager thread


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back for the block, then deliver any that came meanwhile.

    Two layers, because either alone leaves a gap: the signals are blocked in this thread (a
    process spawned here inherits the blocked mask), and in the main thread their Python
    handlers are replaced by a recorder for the block (a signal the kernel hands to another
    thread still runs its handler in the main thread). On the way out the handlers come back,
    the mask is restored, and each recorded signal is raised again, so a Ctrl-C that arrived
    meanwhile raises ``KeyboardInterrupt`` just after the block, not inside it.
    """
    caught: list[int] = []
    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for signum in HELD_SIGNALS:
            previous[signum] = signal.signal(signum, lambda s, f: caught.append(s))
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, HELD_SIGNALS)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler if handler is not None else signal.SIG_DFL)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        for signum in dict.fromkeys(caught):
            signal.raise_signal(signum)


@contextlib.contextmanager
def _no_sigint() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.default_int_handler)


@contextlib.contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """In the main thread, make SIGTERM raise :class:`RunCancelled` for the block (a parent's clean stop)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        raise RunCancelled("cancelled by SIGTERM")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)
