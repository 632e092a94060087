"""Instructor commands: student export (solutions cut) and grading (fresh kernels, timeouts, bad files)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import nbformat
import pytest

from rbsl_lab.cli import main
from rbsl_lab.exercises.grading import format_csv, format_table, grade
from rbsl_lab.exercises.notebooks import STUB, NotebookError, cut_solutions, export_student, notebooks_dir

# The quickest course notebook, used where a real one must run.
QUICK = "02_relabeling"


def test_cut_solutions_keeps_indent_and_matches_nbgrader() -> None:
    src = "def f(x):\n    ### BEGIN SOLUTION\n    return x + 1\n    ### END SOLUTION\n\nprint(1)"
    assert STUB == ("# YOUR CODE HERE", "raise " + "NotImplemented" + "Error()")  # nbgrader's stub
    assert cut_solutions(src) == f"def f(x):\n    {STUB[0]}\n    {STUB[1]}\n\nprint(1)"
    assert cut_solutions("a = 1") == "a = 1"
    with pytest.raises(NotebookError, match="never closed"):
        cut_solutions("### BEGIN SOLUTION\nx = 1")
    with pytest.raises(NotebookError, match="without a"):
        cut_solutions("x = 1\n### END SOLUTION")


def test_export_cuts_every_solution_and_refuses_to_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "student"
    assert main(["exercises", "export", "--student", str(out)]) == 0
    written = sorted(out.glob("*.ipynb"))
    assert [p.name for p in written] == sorted(p.name for p in notebooks_dir().glob("*.ipynb"))
    for p in written:
        nb = nbformat.read(str(p), as_version=4)
        code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
        assert "### BEGIN SOLUTION" not in code
        assert code.count(STUB[1]) >= 1
        assert all(c.outputs == [] for c in nb.cells if c.cell_type == "code")
    before = written[0].read_bytes()
    assert main(["exercises", "export", "--student", str(out)]) == 2
    assert "exists (use --force" in capsys.readouterr().err
    assert written[0].read_bytes() == before


def _corrupt_and_loop(root: Path) -> None:
    bad = root / "mallory"
    bad.mkdir()
    (bad / f"{QUICK}.ipynb").write_text("{ this is not json")
    loop = root / "lou"
    loop.mkdir()
    nb = nbformat.read(str(notebooks_dir() / f"{QUICK}.ipynb"), as_version=4)
    nb.cells.insert(2, nbformat.v4.new_code_cell("while True:\n    pass"))
    nbformat.write(nb, str(loop / f"{QUICK}.ipynb"))


@pytest.mark.slow
def test_grade_reference_student_corrupt_and_endless(tmp_path: Path) -> None:
    ref = tmp_path / "reference"
    ref.mkdir()
    shutil.copy(notebooks_dir() / f"{QUICK}.ipynb", ref)
    student = tmp_path / "student"
    export_student(notebooks_dir(), student)
    for p in student.glob("*.ipynb"):
        if p.stem != QUICK:
            p.unlink()
    _corrupt_and_loop(tmp_path)
    grades = grade([ref, student, tmp_path / "mallory", tmp_path / "lou"], cell_timeout=8)
    by = {(g.student, g.exercise): g for g in grades}
    names = ["future_index", "relabel_goals"]
    assert {g.student for g in grades} == {"reference", "student", "mallory", "lou"}
    for n in names:
        assert by["reference", n].status == "pass"
        assert by["student", n].status == "fail" and by["student", n].reason == "not done"
        assert by["mallory", n].status == "fail" and "not a notebook" in by["mallory", n].reason
        assert by["lou", n].status == "fail" and "8 s timeout" in by["lou", n].reason
    table = format_table(grades)
    assert "reference" in table.splitlines()[1] and "2/2" in table.splitlines()[1]
    assert format_csv(grades).splitlines()[0] == "student,notebook,exercise,status,reason"


def test_grade_cli_json_on_a_non_course_file_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    other = tmp_path / "bob"
    other.mkdir()
    (other / "notes.ipynb").write_text("{}")
    assert main(["exercises", "grade", str(other / "notes.ipynb"), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows == [
        {
            "student": "bob",
            "notebook": "notes.ipynb",
            "exercise": "?",
            "status": "fail",
            "reason": "not one of the course notebooks",
        }
    ]
    assert main(["exercises", "grade", str(tmp_path / "missing.ipynb")]) == 2
    assert "no such notebook or folder" in capsys.readouterr().err
    assert main(["exercises", "grade", str(other), "--timeout", "0"]) == 2
