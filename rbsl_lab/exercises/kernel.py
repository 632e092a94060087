"""The kernel side of grading: run a notebook's cells, call its functions, write what they return.

Run by the grader inside the sandbox as a script (``python -I kernel.py PRELOAD_JSON``), so
it imports nothing of ``rbsl_lab`` itself: it knows no case's expected value, no verdict and
no seed. It speaks JSON lines on its own stdin/stdout (one line per message) and, for each
notebook, forks a fresh child that

1. points its stdin, stdout and stderr at ``/dev/null`` (what the student prints goes nowhere),
2. runs the cells it is given in an IPython shell (magics work as in Jupyter), announcing each,
3. says which of the exercises' functions are defined (``ready``),
4. waits for the grader's inputs (written only now, as ``.npz`` + ``.json``: no pickle), calls
   each function on each case under a profiler that records every ``rbsl_lab`` function it
   reaches, and writes each result as ``.npy`` (``allow_pickle=False``) with a line of metadata
   (``done``).

The parent (this process) relays the messages and kills the child when a cell or a call runs
past the timeout. Whatever the child does to itself (patching modules, printing, reading stack
frames) changes only what it returns; the grader compares the returned data in its own process.
"""

from __future__ import annotations

import json
import os
import select
import signal
import sys
import time
from typing import Any

OUT_LIMIT = 16 << 20  # bytes of one returned array


def _send(fd: int, msg: dict[str, Any]) -> None:
    data = (json.dumps(msg) + "\n").encode()
    while data:
        n = os.write(fd, data)
        data = data[n:]


class _Lines:
    """Line reader over a file descriptor with a timeout (no buffering surprises with fork)."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        self.buf = b""

    def read(self, timeout: float | None) -> dict[str, Any] | None:
        """The next JSON message; None at end of file; raises TimeoutError past ``timeout``."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while b"\n" not in self.buf:
            left = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([self.fd], [], [], left)
            if not ready:
                raise TimeoutError
            chunk = os.read(self.fd, 1 << 16)
            if not chunk:
                return None
            self.buf += chunk
            if len(self.buf) > (8 << 20):
                return None
        line, self.buf = self.buf.split(b"\n", 1)
        try:
            msg = json.loads(line)
        except ValueError:
            return {"op": "garbled"}
        return msg if isinstance(msg, dict) else {"op": "garbled"}


def _shell() -> Any:
    from IPython.core.interactiveshell import InteractiveShell
    from traitlets.config import Config

    cfg = Config()
    cfg.HistoryManager.enabled = False
    return InteractiveShell(config=cfg)  # type: ignore[no-untyped-call]


def _error_of(result: Any) -> tuple[str, str] | None:
    err = result.error_before_exec or result.error_in_exec
    if err is None:
        return None
    return type(err).__name__, str(err)[:200]


def _call_case(fn: Any, kwargs: dict[str, Any], out_path: str) -> dict[str, Any]:
    """Call ``fn`` under a profiler; write its result to ``out_path``; the case's metadata."""
    import threading

    import numpy as np

    calls: set[str] = set()

    def ours(frame: Any) -> bool:
        mod = frame.f_globals.get("__name__", "") if frame is not None else ""
        return isinstance(mod, str) and (mod == "rbsl_lab" or mod.startswith("rbsl_lab."))

    def hook(frame: Any, event: str, arg: Any) -> None:
        # the outermost rbsl_lab function reached: one called from outside the package
        if event == "call" and ours(frame) and not ours(frame.f_back):
            calls.add(f"{frame.f_globals['__name__']}.{frame.f_code.co_qualname}")

    meta: dict[str, Any] = {}
    threading.setprofile(hook)
    sys.setprofile(hook)
    try:
        out = fn(**kwargs)
    except NotImplementedError:
        out, meta["not_done"] = None, True
    except BaseException as exc:  # the student's exception is data here
        out, meta["error"] = None, f"{type(exc).__name__}: {str(exc)[:200]}"
    finally:
        meta["tracing_off"] = sys.getprofile() is not hook
        sys.setprofile(None)
        threading.setprofile(None)
    meta["calls"] = sorted(calls)
    if "not_done" in meta or "error" in meta:
        return meta
    meta["type"] = type(out).__name__
    try:
        arr = np.asarray(out)
    except BaseException as exc:
        meta["bad"] = f"returned a {type(out).__name__} that is not an array ({type(exc).__name__})"
        return meta
    if arr.dtype.kind not in "biuf":
        meta["bad"] = f"returned a {type(out).__name__} of dtype {arr.dtype}, not numbers or booleans"
        return meta
    if arr.nbytes > OUT_LIMIT:
        meta["bad"] = f"returned {arr.nbytes} bytes, more than a case can need"
        return meta
    try:
        np.save(out_path, arr, allow_pickle=False)
    except OSError as exc:
        meta["bad"] = f"its result could not be written ({exc.strerror})"
    return meta


def _child(
    cells: list[dict[str, Any]], names: list[str], stop_on_error: bool, to_parent: int, from_parent: int
) -> None:
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    sys.path.insert(0, os.getcwd())  # Jupyter's '': a student's own module beside the notebook
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the file limit fails, never kills
    shell = _shell()
    errors: list[dict[str, Any]] = []
    for cell in cells:
        _send(to_parent, {"op": "cell", "index": cell["index"]})
        res = shell.run_cell(str(cell["source"]), store_history=False)
        err = _error_of(res)
        if err is not None and cell.get("full", True):
            errors.append({"index": cell["index"], "ename": err[0], "evalue": err[1]})
            if stop_on_error:
                break
    ns = shell.user_ns
    defined = [n for n in names if callable(ns.get(n))]
    _send(to_parent, {"op": "ready", "errors": errors, "defined": defined})
    msg = _Lines(from_parent).read(None)
    if msg is None or msg.get("op") != "call":
        return
    import numpy as np

    folder, out, prefix = str(msg["inputs"]), str(msg["outputs"]), str(msg["prefix"])
    results: dict[str, list[dict[str, Any]]] = {}
    for name, n_cases in dict(msg["cases"]).items():
        fn = ns.get(name)
        results[name] = []
        if not callable(fn):
            continue
        for k in range(int(n_cases)):
            _send(to_parent, {"op": "case", "exercise": name, "case": k})
            stem = os.path.join(folder, f"{prefix}_{name}_{k}")
            with np.load(stem + ".npz", allow_pickle=False) as arrays:
                kwargs: dict[str, Any] = {key: arrays[key] for key in arrays.files}
            with open(stem + ".json", encoding="utf-8") as f:
                scalars = json.load(f)
            kwargs.update(scalars["scalars"])
            kwargs = {key: kwargs[key] for key in scalars["order"]}
            results[name].append(_call_case(fn, kwargs, os.path.join(out, f"{prefix}_{name}_{k}.npy")))
    _send(to_parent, {"op": "done", "results": results})


def _run_one(msg: dict[str, Any], grader_in: _Lines, grader_out: int) -> None:
    """Fork a child for one notebook and relay between it and the grader."""
    up_r, up_w = os.pipe()
    down_r, down_w = os.pipe()
    timeout = float(msg.get("cell_timeout", 120.0))
    pid = os.fork()
    if pid == 0:
        try:
            os.setsid()  # its own session and process group: killed as one when the notebook ends
            os.close(up_r)
            os.close(down_w)
            os.close(grader_in.fd)
            os.close(grader_out)
            _child(list(msg["cells"]), list(msg["names"]), bool(msg.get("stop_on_error")), up_w, down_r)
        finally:
            os._exit(0)
    os.close(up_w)
    os.close(down_r)
    child = _Lines(up_r)
    try:
        while True:
            try:
                m = child.read(timeout)
            except TimeoutError:
                _send(grader_out, {"op": "timeout"})
                return
            if m is None:
                _send(grader_out, {"op": "died"})
                return
            if m.get("op") in ("cell", "case"):
                _send(grader_out, m)
                continue
            if m.get("op") == "ready":
                _send(grader_out, m)
                call = grader_in.read(None)
                if call is None:
                    return
                _send(down_w, call)
                continue
            _send(grader_out, m)
            return
    finally:
        for fd in (up_r, down_w):
            os.close(fd)
        try:
            os.killpg(pid, signal.SIGKILL)
        except OSError:
            pass
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass


def main() -> None:
    """Preload the modules named in ``argv[1]`` (a JSON list), then serve notebooks until EOF."""
    grader_in = _Lines(os.dup(0))
    grader_out = os.dup(1)
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    import importlib

    for name in json.loads(sys.argv[1]) if len(sys.argv) > 1 else []:
        try:
            importlib.import_module(name)
        except Exception:  # a module that fails here fails in its cell, where it is reported
            continue
    _send(grader_out, {"op": "hello"})
    while True:
        msg = grader_in.read(None)
        if msg is None or msg.get("op") != "run":
            return
        _run_one(msg, grader_in, grader_out)


if __name__ == "__main__":
    main()
