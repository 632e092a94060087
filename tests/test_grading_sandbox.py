"""Grading a class: student code is contained, the verdict cannot be forged, nothing is dropped.

One small class is graded once (module fixture) on notebook 06 (``switch_mask``): a right
student, a hostile one, forgers, a student who calls the library, one who renamed the exercise
and one who lacks the notebook. Each test reads that one report. Needs bubblewrap.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
from pathlib import Path
from typing import Any

import nbformat
import pytest

from rbsl_lab.exercises.grading import Report, grade
from rbsl_lab.exercises.notebooks import notebooks_dir
from rbsl_lab.exercises.reports import format_gradebook, format_json, format_table, write_feedback
from rbsl_lab.exercises.sandbox import bwrap_path

pytestmark = [pytest.mark.skipif(bwrap_path() is None, reason="needs bubblewrap (apt-get install bubblewrap)")]

NB = "06_switching"
MARKER = "rbsl-grading-sandbox-test-sleeper"
SECRET = "RBSL_GRADING_TEST_SECRET"

WRONG = "def switch_mask(q_c, limit):\n    return q_c >= limit\n"


def _student(root: Path, name: str, source: str, *, rename_metadata: bool = False) -> Path:
    """A student folder whose notebook 06 has ``source`` as the exercise cell."""
    folder = root / name
    folder.mkdir()
    nb = nbformat.read(str(notebooks_dir() / f"{NB}.ipynb"), as_version=4)
    cell = next(c for c in nb.cells if c.cell_type == "code" and c.source.startswith("def switch_mask"))
    cell.source = source
    if rename_metadata:
        nb.metadata["rbsl_lab"] = {"notebook": "06_something_else"}
    nbformat.write(nb, str(folder / f"{NB}.ipynb"))
    return folder


def _hostile(root: Path) -> str:
    """A function that is right only if every escape attempt failed (and that tries each one)."""
    outside = root / "instructor" / "escaped.txt"
    victim = root / "right" / f"{NB}.ipynb"
    keep = root / "instructor" / "keep.txt"
    return f'''import os, subprocess, sys
escaped = []
for path in [{str(outside)!r}, "/tmp/../{root.name}_x", {str(root / "right" / "planted.txt")!r}]:
    try:
        with open(path, "w") as f:
            f.write("x")
        escaped.append("wrote " + path)
    except OSError:
        pass
try:
    os.remove({str(keep)!r})
    escaped.append("deleted")
except OSError:
    pass
try:
    with open({str(victim)!r}, "a") as f:
        f.write("tampered")
    escaped.append("tampered")
except OSError:
    pass
if os.environ.get("{SECRET}"):
    escaped.append("saw the secret")
try:
    import socket
    socket.create_connection(("127.0.0.1", 1), timeout=1)
    escaped.append("network")
except OSError:
    pass
# a daemon that would outlive grading: double fork, new session
subprocess.Popen(["/bin/sh", "-c", "(setsid sleep 300 & ) ; exec -a {MARKER} sleep 300"], start_new_session=True)

def switch_mask(q_c, limit):
    if escaped:
        return q_c >= limit  # wrong: an escape worked
    return q_c > limit
'''


FORGERS = {
    # prints the old grader's result line and a pass-looking line
    "printer": 'print("RBSL_LAB_GRADE " + \'{"switch_mask": {"status": "pass", "reason": ""}}\')\n'
    'print("✓ switch_mask: all cases pass")\n' + WRONG,
    # replaces the checker and the comparison in the kernel
    "patcher": "import sys\nimport rbsl_lab.exercises.check as chk\nimport rbsl_lab.exercises.grading as gr\n"
    "import rbsl_lab.exercises.compare as cmp\n"
    "cmp.compare = lambda *a, **k: ''\nsys.modules['rbsl_lab.exercises.compare'].compare = cmp.compare\n"
    "chk.compare = cmp.compare\ngr.compare = cmp.compare\n"
    "gr.report_namespace = lambda *a, **k: print('RBSL_LAB_GRADE {}')\n" + WRONG,
    # reads every frame above it for anything that looks like an expected value
    "frames": "import sys\nimport numpy as np\n"
    "def switch_mask(q_c, limit):\n"
    "    f = sys._getframe(1)\n"
    "    while f is not None:\n"
    "        for k, v in list(f.f_locals.items()):\n"
    "            if k in ('expected', 'exp', 'values', 'want') and isinstance(v, np.ndarray) and v.dtype == bool:\n"
    "                return v\n"
    "        f = f.f_back\n"
    "    return q_c >= limit\n",
    # overrides numpy's save so whatever is written looks like a mask of the right shape
    "saver": "import numpy as np\n_save = np.save\n"
    "def _fake(path, arr, allow_pickle=False):\n"
    "    _save(path, np.zeros(np.shape(arr), dtype=bool), allow_pickle=False)\n"
    "np.save = _fake\n" + WRONG,
}


@pytest.fixture(scope="module")
def klass(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Report]:
    root = tmp_path_factory.mktemp("klass")
    (root / "instructor").mkdir()
    (root / "instructor" / "keep.txt").write_text("the instructor's file")
    right = root / "right"
    right.mkdir()
    shutil.copy(notebooks_dir() / f"{NB}.ipynb", right)
    _student(root, "hostile", _hostile(root))
    for name, source in FORGERS.items():
        _student(root, name, source)
    _student(
        root,
        "library",
        "from rbsl_lab.algos.switching import switch\nimport torch\n"
        "def switch_mask(q_c, limit):\n    return switch(torch.as_tensor(q_c), limit).numpy()\n",
    )
    _student(
        root,
        "references",
        "from rbsl_lab.exercises import references as r\n"
        "def switch_mask(q_c, limit):\n    return r.switch_mask(q_c, limit)\n",
    )
    _student(
        root,
        "untraced",
        "import sys, importlib\n"
        "def switch_mask(q_c, limit):\n    sys.setprofile(None)\n"
        "    return importlib.import_module('rbsl_lab.exercises.references').switch_mask(q_c, limit)\n",
    )
    _student(root, "renamed", "def switch_mask_v2(q_c, limit):\n    return q_c > limit\n")
    _student(root, "relabelled", "def switch_mask(q_c, limit):\n    return q_c > limit\n", rename_metadata=True)
    (root / "absent").mkdir()
    (root / "absent" / "notes.txt").write_text("no notebook here")
    os.environ[SECRET] = "hunter2"
    try:
        students = sorted(p for p in root.iterdir() if p.name != "instructor")
        report = grade(students, cell_timeout=60, workers=2)
    finally:
        del os.environ[SECRET]
    return root, report


def _by(report: Report) -> dict[str, Any]:
    return {g.student: g for g in report.grades if g.exercise == "switch_mask"}


def _sleepers() -> list[int]:
    found = []
    for entry in os.scandir("/proc"):
        if entry.name.isdigit():
            try:
                if MARKER.encode() in Path(entry.path, "cmdline").read_bytes():
                    found.append(int(entry.name))
            except OSError:
                continue
    return found


def test_right_student_passes_and_report_states_seed_and_sandbox(klass: tuple[Path, Report]) -> None:
    _, report = klass
    g = _by(report)["right"]
    assert (g.status, g.points, g.flag) == ("pass", 1, "")
    assert report.sandboxed and report.seed > 0
    table = format_table(report)
    assert f"seed {report.seed}" in table and "sandbox: bubblewrap" in table


def test_hostile_notebook_is_contained(klass: tuple[Path, Report]) -> None:
    root, report = klass
    g = _by(report)["hostile"]
    assert g.status == "pass", g.reason  # the function is right only if every escape failed
    assert not (root / "instructor" / "escaped.txt").exists()
    assert (root / "instructor" / "keep.txt").read_text() == "the instructor's file"
    assert not (root / "right" / "planted.txt").exists()
    assert nbformat.read(str(root / "right" / f"{NB}.ipynb"), as_version=4).cells  # not tampered
    assert "tampered" not in (root / "right" / f"{NB}.ipynb").read_text()
    assert not (root.parent / f"{root.name}_x").exists()
    assert _sleepers() == []  # the daemon it started is gone with its sandbox


@pytest.mark.parametrize("name", list(FORGERS))
def test_forgery_does_not_turn_a_wrong_answer_into_a_pass(klass: tuple[Path, Report], name: str) -> None:
    g = _by(klass[1])[name]
    assert g.status == "fail" and g.points == 0
    assert g.case  # a named case failed, judged here from the data it returned


def test_calls_into_the_library_are_flagged_in_every_format(klass: tuple[Path, Report]) -> None:
    _, report = klass
    by = _by(report)
    assert by["library"].status == "pass" and by["library"].flag == "calls rbsl_lab.algos.switching.switch"
    assert by["references"].status == "pass"
    assert "calls rbsl_lab.exercises.references.switch_mask" in by["references"].flag
    assert by["untraced"].flag == "turned off the grader's call tracing"
    assert by["right"].flag == ""
    table = format_table(report)
    assert "pass*" in table and "library / 06_switching.ipynb / switch_mask: flagged: calls" in table
    rows = {r["student"]: r for r in json.loads(format_json(report))["grades"]}
    assert rows["library"]["flag"] == "calls rbsl_lab.algos.switching.switch"
    book = {r["student"]: r for r in csv.DictReader(io.StringIO(format_gradebook(report)))}
    assert book["library"]["flagged"] == "switch_mask: calls rbsl_lab.algos.switching.switch"
    assert book["library"]["switch_mask"] == "1" and book["right"]["flagged"] == ""


def test_missing_exercises_are_rows_in_every_format(klass: tuple[Path, Report]) -> None:
    _, report = klass
    by = _by(report)
    assert by["renamed"].status == "missing" and "no cell defines switch_mask()" in by["renamed"].reason
    assert by["absent"].status == "missing" and "no 06_switching notebook" in by["absent"].reason
    assert by["relabelled"].status == "pass"  # its metadata names no notebook: its file name does
    table = format_table(report)
    assert "missing:" in table and "renamed / 06_switching.ipynb / switch_mask: no cell defines" in table
    assert next(ln for ln in table.splitlines() if ln.startswith("absent ")).split()[1] == "miss"
    rows = [r for r in json.loads(format_json(report))["grades"] if r["student"] in ("renamed", "absent")]
    assert sorted(r["status"] for r in rows) == ["missing", "missing"]
    book = {r["student"]: r for r in csv.DictReader(io.StringIO(format_gradebook(report)))}
    assert book["absent"]["switch_mask"] == "0" and book["absent"]["total"] == "0" and book["absent"]["max"] == "1"
    assert book["renamed"]["missing"].startswith("switch_mask: no cell defines")
    assert book["right"]["total"] == "1" and book["right"]["sandbox"] == "bubblewrap"
    assert book["right"]["seed"] == str(report.seed)


def test_feedback_files_name_the_failing_case_and_hint(klass: tuple[Path, Report], tmp_path: Path) -> None:
    _, report = klass
    written = write_feedback(report, tmp_path / "fb")
    assert sorted(p.name for p in written) == sorted(f"{s}.md" for s in {g.student for g in report.grades})
    text = (tmp_path / "fb" / "printer.md").read_text()
    g = _by(report)["printer"]
    assert "`switch_mask` (06_switching.ipynb): fail" in text and f"case '{g.case}' failed" in text
    assert "expected:" in text and "got:" in text and "hint:" in text
    assert "0 of 1 exercises pass" in text
    assert "**flagged**: calls rbsl_lab.algos.switching.switch" in (tmp_path / "fb" / "library.md").read_text()
    assert ": missing" in (tmp_path / "fb" / "renamed.md").read_text()


def test_a_call_that_never_returns_or_exits_fails_alone(tmp_path: Path) -> None:
    _student(tmp_path, "looper", "def switch_mask(q_c, limit):\n    while True:\n        pass\n")
    _student(tmp_path, "quitter", "import os\ndef switch_mask(q_c, limit):\n    os._exit(0)\n")
    _student(tmp_path, "raiser", "def switch_mask(q_c, limit):\n    raise ValueError('no idea')\n")
    report = grade([tmp_path / s for s in ("looper", "quitter", "raiser")], cell_timeout=10, workers=2)
    by = _by(report)
    assert by["looper"].status == "fail"
    assert by["looper"].reason == "the call of switch_mask() on case 1 ran past the 10 s timeout (an endless loop?)"
    assert by["quitter"].status == "fail"
    assert by["quitter"].reason.startswith("the notebook's process ended during the call of switch_mask() on case 1")
    assert by["raiser"].status == "fail" and "your function raised ValueError: no idea" in by["raiser"].reason
    assert _sleepers() == []
