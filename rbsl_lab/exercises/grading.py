"""Grade filled-in notebooks: contained, with the verdict made here, never in the kernel.

For each student (a folder of notebooks, or the folder of a notebook file given), the grader

1. reads the notebooks and picks the cells to run: by default the cells tagged ``imports`` or
   ``exercise`` and any cell that defines an exercise's function, plus only the ``import``,
   ``def`` and ``class`` statements (and constant assignments) of the other cells, so helpers
   are there but the 3-D views and figures are not; with ``run_all`` every cell;
2. starts one :class:`~rbsl_lab.exercises.sandbox.Sandbox` for the student, in which
   :mod:`rbsl_lab.exercises.kernel` runs each notebook in a fresh forked child;
3. after a notebook's cells have run, writes only the inputs of the cases (fixed ones, then
   random ones from a seed drawn fresh for each grading run) into an exchange folder outside the
   copy, read-only in the sandbox; the child calls the functions and writes what they return as
   ``.npy`` data into a second one;
4. loads those arrays (``allow_pickle=False``) and compares them with the reference's values in
   this process (:func:`~rbsl_lab.exercises.compare.compare`: shape, dtype kind, value).

So nothing printed, patched or read inside the kernel can reach the verdict. A function that
reaches into ``rbsl_lab`` (the library's implementation, or :mod:`rbsl_lab.exercises`) while
it is called is ``flagged`` (it may still pass). An exercise no cell defines, and the
exercises of a course notebook a student lacks, are rows with status ``missing``.
"""

from __future__ import annotations

import ast
import json
import os
import secrets
import select
import shutil
import stat
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rbsl_lab.exercises import kernel as kernel_module
from rbsl_lab.exercises.compare import compare
from rbsl_lab.exercises.notebooks import NotebookError, read_notebook
from rbsl_lab.exercises.registry import EXERCISES, Case, Exercise, notebook_exercises
from rbsl_lab.exercises.sandbox import Limits, Sandbox, SandboxUnavailable, probe

KNOWN_NOTEBOOKS: tuple[str, ...] = tuple(dict.fromkeys(e.notebook for e in EXERCISES.values()))
FULL_TAGS = frozenset({"imports", "exercise"})
# Packages whose modules a sandbox imports before it forks a child per notebook (a speed-up only).
PRELOAD_PACKAGES = frozenset({"numpy", "torch", "rbsl_lab", "math", "plotly", "gymnasium", "gymnasium_robotics"})
PRELOAD_ALWAYS = ("numpy", "IPython.core.interactiveshell", "traitlets.config")
NOT_COURSE = "not one of the course notebooks"


@dataclass(frozen=True)
class Grade:
    """One student's result on one exercise.

    Attributes:
        student: The student (their folder's name).
        notebook: The notebook file graded (``""`` when it is missing).
        exercise: The exercise (``"?"`` for a file that is no course notebook).
        status: ``"pass"``, ``"fail"`` or ``"missing"``.
        reason: Why it failed or is missing (``""`` on a pass).
        points: 1 for a pass, else 0.
        case: The failing case's name, if a case failed.
        hint: The exercise's hint, on a failure.
        flag: ``""``, or what was noticed (``"calls rbsl_lab.algos.switching.switch"``).
        detail: The failing case's inputs, expected and received values (for feedback).
    """

    student: str
    notebook: str
    exercise: str
    status: str
    reason: str
    points: int = 0
    case: str = ""
    hint: str = ""
    flag: str = ""
    detail: str = ""


@dataclass(frozen=True)
class Report:
    """A grading run: the grades and how they were made."""

    grades: list[Grade]
    seed: int
    sandboxed: bool
    run_all: bool
    exercises: list[str] = field(default_factory=list)

    @property
    def containment(self) -> str:
        """One line saying how student code ran."""
        if self.sandboxed:
            return "sandbox: bubblewrap (namespaces, no network, read-only system, limits)"
        return "NOT SANDBOXED (--no-sandbox): student code ran with the grader's rights"


@dataclass(frozen=True)
class _Expected:
    cases: list[Case]
    values: list[Any]


# ---- which cells run -------------------------------------------------------------------------


def _python_of(source: str) -> str:
    """A cell's source as plain Python (IPython's magics turned into calls)."""
    from IPython.core.inputtransformer2 import TransformerManager

    try:
        return str(TransformerManager().transform_cell(source))  # type: ignore[no-untyped-call]
    except Exception:
        return source


def _defined_names(tree: ast.AST) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
        elif isinstance(node, ast.AnnAssign | ast.AugAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def _is_literal(node: ast.AST) -> bool:
    try:
        ast.literal_eval(node)
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        return False
    return True


def _definitions_only(tree: ast.Module) -> str:
    keep: list[ast.stmt] = []
    for node in tree.body:
        if isinstance(node, ast.Import | ast.ImportFrom | ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            keep.append(node)
        elif isinstance(node, ast.Assign) and _is_literal(node.value):
            keep.append(node)
    return ast.unparse(ast.Module(body=keep, type_ignores=[])) if keep else ""


@dataclass(frozen=True)
class Program:
    """What runs of one notebook: ``cells`` for the kernel, and the names any cell defines."""

    cells: list[dict[str, Any]]
    defines: set[str]
    imports: set[str]


def select_cells(nb: Any, names: list[str], run_all: bool) -> Program:
    """The cells to run of a notebook (see the module's docstring) and what they define.

    Args:
        nb: The notebook (nbformat).
        names: The notebook's exercises.
        run_all: Every cell, in full.

    Returns:
        The cells (``index`` 1-based, ``source``, ``full``), every name defined anywhere in
        the notebook, and the modules its selected cells import.
    """
    cells: list[dict[str, Any]] = []
    defines: set[str] = set()
    imports: set[str] = set()
    for i, cell in enumerate(nb.cells):
        if cell.get("cell_type") != "code":
            continue
        source = str(cell.get("source", ""))
        tags = cell.get("metadata", {}).get("tags", [])
        tags = set(tags) if isinstance(tags, list) else set()
        try:
            tree: ast.Module | None = ast.parse(_python_of(source))
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            tree = None
        cell_defines = _defined_names(tree) if tree is not None else set()
        defines |= cell_defines
        full = run_all or bool(tags & FULL_TAGS) or bool(cell_defines & set(names))
        if full:
            cells.append({"index": i + 1, "source": source, "full": True})
        elif tree is not None:
            part = _definitions_only(tree)
            if part:
                cells.append({"index": i + 1, "source": part, "full": False})
        if tree is not None:
            for node in tree.body:
                if isinstance(node, ast.Import):
                    imports.update(a.name for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    imports.add(node.module)
    return Program(cells, defines, imports)


# ---- talking to one student's sandbox --------------------------------------------------------


class _SandboxGone(Exception):
    """The sandbox's process stopped answering or said something it should not."""


class _Session:
    """One student's sandbox and the JSON-lines conversation with its kernel side."""

    def __init__(self, folder: Path | None, preload: list[str], sandboxed: bool, fast: bool, timeout: float) -> None:
        command = [sys.executable, "-I", str(Path(kernel_module.__file__).resolve()), json.dumps(preload)]
        self.box = Sandbox(folder, command, sandboxed=sandboxed, fast=fast, limits=Limits())
        self.buf = b""
        self.timeout = timeout
        try:
            hello = self._read(max(180.0, timeout))
            if hello.get("op") != "hello":
                raise _SandboxGone("the sandbox did not start")
        except BaseException:
            self.box.close()
            raise

    def _read(self, timeout: float) -> dict[str, Any]:
        out = self.box.proc.stdout
        assert out is not None
        fd = out.fileno()
        while b"\n" not in self.buf:
            ready, _, _ = select.select([fd], [], [], timeout)
            if not ready:
                raise _SandboxGone(f"the sandbox stopped answering for {timeout:g} s")
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                raise _SandboxGone("the sandbox's process ended")
            self.buf += chunk
            if len(self.buf) > (8 << 20):
                raise _SandboxGone("the sandbox sent too much")
        line, self.buf = self.buf.split(b"\n", 1)
        try:
            msg = json.loads(line)
        except ValueError as exc:
            raise _SandboxGone("the sandbox sent something that is not a message") from exc
        if not isinstance(msg, dict):
            raise _SandboxGone("the sandbox sent something that is not a message")
        return msg

    def _send(self, msg: dict[str, Any]) -> None:
        stdin = self.box.proc.stdin
        assert stdin is not None
        try:
            stdin.write((json.dumps(msg) + "\n").encode())
            stdin.flush()
        except OSError as exc:
            raise _SandboxGone("the sandbox's process ended") from exc

    def _write_inputs(self, prefix: str, expected: dict[str, _Expected], names: list[str]) -> dict[str, int]:
        folder = self.box.inputs
        for old in folder.iterdir():  # the previous notebook's
            old.unlink()
        counts: dict[str, int] = {}
        for name in names:
            exp = expected[name]
            for k, case in enumerate(exp.cases):
                arrays = {key: v for key, v in case.inputs.items() if isinstance(v, np.ndarray)}
                scalars = {key: _plain(v) for key, v in case.inputs.items() if not isinstance(v, np.ndarray)}
                stem = f"{prefix}_{name}_{k}"
                np.savez(folder / f"{stem}.npz", **arrays)  # type: ignore[arg-type]
                (folder / f"{stem}.json").write_text(json.dumps({"scalars": scalars, "order": list(case.inputs)}))
            counts[name] = len(exp.cases)
        return counts

    def run(
        self, program: Program, names: list[str], expected: dict[str, _Expected], stop_on_error: bool
    ) -> dict[str, Any]:
        """Run one notebook; ``{"outcome", "errors", "defined", "results", "folder"}``."""
        self._send(
            {
                "op": "run",
                "cells": program.cells,
                "names": names,
                "cell_timeout": self.timeout,
                "stop_on_error": stop_on_error,
            }
        )
        where = "starting"
        ready: dict[str, Any] | None = None
        defined: list[str] = []
        prefix = secrets.token_hex(8)
        grace = self.timeout + 60.0
        while True:
            msg = self._read(grace)
            op = msg.get("op")
            if op == "cell":
                where = f"cell {msg.get('index')}"
            elif op == "case":
                where = f"the call of {msg.get('exercise')}() on case {int(msg.get('case', 0)) + 1}"
            elif op == "timeout":
                return {"outcome": "timeout", "where": where}
            elif op == "died":
                return {"outcome": "died", "where": where}
            elif op == "ready":
                defined = [n for n in msg.get("defined", []) if isinstance(n, str) and n in names]
                counts = self._write_inputs(prefix, expected, defined)
                call = {"inputs": self.box.inputs_inside, "outputs": self.box.outputs_inside, "prefix": prefix}
                self._send({"op": "call", **call, "cases": counts})
                ready = msg
            elif op == "done" and ready is not None:
                return {
                    "outcome": "done",
                    "errors": ready.get("errors", []),
                    "defined": defined,
                    "results": msg.get("results", {}),
                    "prefix": prefix,
                }
            else:
                raise _SandboxGone("the sandbox sent something that is not a message")

    def close(self) -> None:
        """End the sandbox (everything in it) and delete the copy."""
        self.box.close()


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    return v


# ---- the verdict -----------------------------------------------------------------------------


def _load_output(folder: Path, name: str) -> Any:
    """A returned array from the sandbox's out folder: a plain file (no link), small, no pickle."""
    fd = os.open(folder / name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode) or st.st_size > kernel_module.OUT_LIMIT + 4096:
            raise ValueError("not a plain file of a sensible size")
        return np.load(f, allow_pickle=False)


def _flag(calls: set[str], tracing_off: bool) -> str:
    parts: list[str] = []
    if calls:
        shown = sorted(calls)
        parts.append("calls " + ", ".join(shown[:3]) + (f" (+{len(shown) - 3} more)" if len(shown) > 3 else ""))
    if tracing_off:
        parts.append("turned off the grader's call tracing")
    return "; ".join(parts)


def _judge(student: str, notebook: str, ex: Exercise, exp: _Expected, metas: Any, folder: Path, prefix: str) -> Grade:
    """The grade of one exercise from the metadata and arrays the kernel wrote."""
    from rbsl_lab.exercises.check import failure_message

    if not isinstance(metas, list) or len(metas) != len(exp.cases):
        return Grade(student, notebook, ex.name, "fail", "the kernel returned no results", hint=ex.hint)
    calls: set[str] = set()
    tracing_off = False
    failure: Grade | None = None
    for k, (case, expected, meta) in enumerate(zip(exp.cases, exp.values, metas, strict=True)):
        if not isinstance(meta, dict):
            meta = {"bad": "no result"}
        calls.update(str(c) for c in meta.get("calls", []) if isinstance(c, str))
        tracing_off = tracing_off or bool(meta.get("tracing_off"))
        if failure is not None:
            continue
        why = ""
        got: Any = "(nothing)"
        if meta.get("not_done"):
            failure = Grade(student, notebook, ex.name, "fail", "not done", hint=ex.hint)
            continue
        if "error" in meta:
            why = f"your function raised {str(meta['error'])[:200]}"
            got = "(an exception)"
        elif "bad" in meta:
            why = str(meta["bad"])[:200]
        else:
            try:
                got = _load_output(folder, f"{prefix}_{ex.name}_{k}.npy")
            except (OSError, ValueError, EOFError) as exc:
                why = f"its result could not be read ({type(exc).__name__})"
            else:
                why = compare(expected, got, ex.atol)
        if why:
            detail = failure_message(ex, case, why, expected, got)
            failure = Grade(
                student,
                notebook,
                ex.name,
                "fail",
                f"case '{case.name}': {why}",
                case=case.name,
                hint=ex.hint,
                detail=detail,
            )
    flag = _flag(calls, tracing_off)
    if failure is not None:
        return Grade(**{**failure.__dict__, "flag": flag})
    return Grade(student, notebook, ex.name, "pass", "", points=1, flag=flag)


# ---- the whole run ---------------------------------------------------------------------------


def notebook_paths(targets: Iterable[Path]) -> list[tuple[str, Path]]:
    """``(student, notebook path)`` for each file given, and each ``*.ipynb`` of each folder given."""
    found: list[tuple[str, Path]] = []
    for target in targets:
        if target.is_dir():
            found.extend((target.resolve().name, p) for p in sorted(target.glob("*.ipynb")))
        else:
            found.append((target.resolve().parent.name, target))
    return found


def notebook_id(nb: Any, path: Path) -> str | None:
    """Which course notebook a file is: its file stem if that names one, else its ``metadata.rbsl_lab.notebook``.

    The file name wins, so a metadata edit cannot move a notebook's exercises elsewhere; the
    metadata still recognises a renamed copy (``02_relabeling (1).ipynb``).
    """
    if path.stem in KNOWN_NOTEBOOKS:
        return path.stem
    meta = nb.metadata.get("rbsl_lab", {}) if nb is not None else {}
    name = meta.get("notebook") if isinstance(meta, dict) else None
    if isinstance(name, str) and name in KNOWN_NOTEBOOKS:
        return name
    return None


@dataclass
class _Work:
    student: str
    folder: Path | None
    files: list[Path]
    items: list[tuple[Path, str, Any]] = field(default_factory=list)  # (path, notebook id, notebook)
    rows: list[Grade] = field(default_factory=list)


def _plan(targets: Iterable[Path]) -> list[_Work]:
    works: dict[str, _Work] = {}
    for target in targets:
        if target.is_dir():
            student = target.resolve().name
            work = works.setdefault(student, _Work(student, target, []))
            work.folder = target
            work.files.extend(sorted(target.glob("*.ipynb")))
        else:
            student = target.resolve().parent.name
            work = works.setdefault(student, _Work(student, None, []))
            work.files.append(target)
    for work in works.values():
        seen: dict[str, Path] = {}
        for path in work.files:
            try:
                nb: Any = read_notebook(path)
            except NotebookError as exc:
                nb_id = notebook_id(None, path)
                reason = str(exc).split(": ", 1)[-1]
                if nb_id is None:
                    work.rows.append(Grade(work.student, path.name, "?", "fail", f"{NOT_COURSE} ({reason})"))
                else:
                    seen[nb_id] = path
                    work.rows.extend(
                        Grade(work.student, path.name, n, "fail", reason, hint=EXERCISES[n].hint)
                        for n in notebook_exercises(nb_id)
                    )
                continue
            nb_id = notebook_id(nb, path)
            if nb_id is None:
                work.rows.append(Grade(work.student, path.name, "?", "fail", NOT_COURSE))
            elif nb_id in seen:
                work.rows.append(
                    Grade(
                        work.student,
                        path.name,
                        "?",
                        "fail",
                        f"a second {nb_id} notebook ({seen[nb_id].name} was graded)",
                    )
                )
            else:
                seen[nb_id] = path
                work.items.append((path, nb_id, nb))
    return list(works.values())


def draw_seed() -> int:
    """A fresh seed for a grading run's random cases (the notebooks cannot know it)."""
    return secrets.randbelow(2**31 - 1) + 1


def _grade_student(
    work: _Work,
    expected: dict[str, _Expected],
    cell_timeout: float,
    fast: bool,
    run_all: bool,
    sandboxed: bool,
    progress: Callable[[str], None] | None,
) -> list[Grade]:
    if not work.items:
        return []
    programs = []
    preload = set(PRELOAD_ALWAYS)
    for path, nb_id, nb in work.items:
        names = notebook_exercises(nb_id)
        program = select_cells(nb, names, run_all)
        programs.append((path, nb_id, names, program))
        preload |= {m for m in program.imports if m.split(".")[0] in PRELOAD_PACKAGES}
    folder = work.folder
    copied: Path | None = folder
    temp: Path | None = None
    if folder is None:  # single files: copy only them and the Python files beside them
        temp = Path(tempfile.mkdtemp(prefix="rbsl-grade-files-"))
        copied = temp / work.student
        copied.mkdir()
        for path, _, _, _ in programs:
            shutil.copy(path, copied / path.name)
        for py in {p.parent for p, _, _, _ in programs}:
            for f in py.glob("*.py"):
                shutil.copy(f, copied / f.name)
    rows: list[Grade] = []
    session: _Session | None = None
    try:
        for path, _nb_id, names, program in programs:
            if progress is not None:
                progress(f"grading {work.student}/{path.name} ({len(names)} exercises)")

            def fail_all(reason: str, names: list[str] = names, path: Path = path) -> None:
                rows.extend(Grade(work.student, path.name, n, "fail", reason, hint=EXERCISES[n].hint) for n in names)

            try:
                if session is None:
                    session = _Session(copied, sorted(preload), sandboxed, fast, cell_timeout)
                res = session.run(program, names, expected, stop_on_error=run_all)
            except (_SandboxGone, ValueError, TypeError, KeyError, AttributeError) as exc:
                # a message the kernel side should not send (a notebook can reach its pipe)
                fail_all(
                    str(exc)
                    if isinstance(exc, _SandboxGone)
                    else f"the sandbox sent a bad message ({type(exc).__name__})"
                )
                if session is not None:
                    session.close()
                session = None
                continue
            if res["outcome"] == "timeout":
                fail_all(f"{res['where']} ran past the {cell_timeout:g} s timeout (an endless loop?)")
                continue
            if res["outcome"] == "died":
                fail_all(f"the notebook's process ended during {res['where']} (out of memory, or it exited)")
                continue
            errors = [e for e in res["errors"] if isinstance(e, dict)]
            first = (
                f"cell {errors[0].get('index')} raised {errors[0].get('ename')}: {str(errors[0].get('evalue'))[:160]}"
                if errors
                else ""
            )
            if run_all and errors:
                fail_all(first)
                continue
            for name in names:
                ex = EXERCISES[name]
                if name not in res["defined"]:
                    if name in program.defines:
                        why = f"no function {name}() after its cells ran" + (f" ({first})" if first else "")
                        rows.append(Grade(work.student, path.name, name, "fail", why, hint=ex.hint))
                    else:
                        why = f"no cell defines {name}() (deleted or renamed?)"
                        rows.append(Grade(work.student, path.name, name, "missing", why))
                    continue
                results = res["results"] if isinstance(res["results"], dict) else {}
                try:
                    g = _judge(
                        work.student,
                        path.name,
                        ex,
                        expected[name],
                        results.get(name),
                        session.box.outputs,
                        res["prefix"],
                    )
                    if not run_all and "raised NameError" in g.reason:
                        note = " (by default only the exercise and import cells, and the other cells' definitions, run)"
                        g = Grade(**{**g.__dict__, "reason": g.reason + note})
                    rows.append(g)
                except Exception as exc:  # what came back is the student's data: never a crash here
                    why = f"the kernel returned unreadable results ({type(exc).__name__})"
                    rows.append(Grade(work.student, path.name, name, "fail", why, hint=ex.hint))
            for old in session.box.outputs.iterdir():
                try:
                    old.unlink()
                except OSError:
                    pass
    finally:
        if session is not None:
            session.close()
        if temp is not None:
            shutil.rmtree(temp, ignore_errors=True)
    return rows


def grade(
    targets: Iterable[Path],
    cell_timeout: float = 120.0,
    fast: bool = True,
    run_all: bool = False,
    workers: int = 1,
    sandbox: bool = True,
    seed: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> Report:
    """Grade notebooks (files, or folders of them: one folder per student).

    Args:
        targets: Notebook files or folders.
        cell_timeout: Seconds each cell, and each exercise's calls, may run.
        fast: Run in fast mode (``RBSL_LAB_FAST=1``).
        run_all: Run every cell of each notebook (an error in any cell fails its exercises).
        workers: Students graded at once.
        sandbox: Contain student code with bubblewrap (refused where it cannot be had).
        seed: Seed of the random cases (default: drawn fresh).
        progress: Called with a line before each notebook runs.

    Returns:
        The report: one :class:`Grade` per student and exercise of every course notebook any
        student handed in (``missing`` where a student's notebook lacks it or there is no such
        notebook), plus a failing row (exercise ``"?"``) per file that is no course notebook.

    Raises:
        SandboxUnavailable: ``sandbox`` and no sandbox can be made here.
    """
    if sandbox:
        why = probe()
        if why:
            raise SandboxUnavailable(f"{why}; or pass --no-sandbox to grade without containment")
    seed = draw_seed() if seed is None else int(seed)
    works = _plan(targets)
    wanted = [nb for nb in KNOWN_NOTEBOOKS if any(nb == i for w in works for _, i, _ in w.items)]
    wanted += [
        nb
        for nb in KNOWN_NOTEBOOKS
        if nb not in wanted and any(g.notebook and g.exercise in notebook_exercises(nb) for w in works for g in w.rows)
    ]
    names = [n for nb in wanted for n in notebook_exercises(nb)]
    expected: dict[str, _Expected] = {}
    for name in names:
        ex = EXERCISES[name]
        cases = ex.cases(seed)
        expected[name] = _Expected(cases, [ex.reference(**_copy_inputs(c.inputs)) for c in cases])
    lock = threading.Lock()

    def say(line: str) -> None:
        if progress is not None:
            with lock:
                progress(line)

    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        futures = [pool.submit(_grade_student, w, expected, cell_timeout, fast, run_all, sandbox, say) for w in works]
        per_student = [f.result() for f in futures]
    grades: list[Grade] = []
    for work, rows in zip(works, per_student, strict=True):
        have = {(g.exercise) for g in work.rows + rows}
        mine = work.rows + rows
        for nb in wanted:
            for n in notebook_exercises(nb):
                if n not in have:
                    mine.append(Grade(work.student, "", n, "missing", f"no {nb} notebook in the folder"))
        order = {n: i for i, n in enumerate(names)}
        mine.sort(key=lambda g: (order.get(g.exercise, len(order)), g.notebook))
        grades.extend(mine)
    return Report(grades, seed, sandbox, run_all, names)


def _copy_inputs(inputs: dict[str, Any]) -> dict[str, Any]:
    import copy

    return copy.deepcopy(inputs)
