"""Instructor commands: student export (solutions cut) and grading (fresh kernels, timeouts, bad files)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import nbformat
import pytest

from rbsl_lab.cli import main
from rbsl_lab.exercises import sandbox
from rbsl_lab.exercises.grading import grade
from rbsl_lab.exercises.notebooks import STUB, NotebookError, cut_solutions, export_student, notebooks_dir
from rbsl_lab.exercises.reports import format_gradebook, format_table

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
    cell = next(c for c in nb.cells if c.source.startswith("def future_index"))
    cell.source = "while True:\n    pass\n" + cell.source  # an exercise cell: it runs in the default mode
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
    report = grade([ref, student, tmp_path / "mallory", tmp_path / "lou"], cell_timeout=8, workers=2)
    grades = report.grades
    by = {(g.student, g.exercise): g for g in grades}
    names = ["future_index", "relabel_goals"]
    assert {g.student for g in grades} == {"reference", "student", "mallory", "lou"}
    for n in names:
        assert by["reference", n].status == "pass"
        assert by["student", n].status == "fail" and by["student", n].reason == "not done"
        assert by["mallory", n].status == "fail" and "not a notebook" in by["mallory", n].reason
        assert by["lou", n].status == "fail" and "ran past the 8 s timeout" in by["lou", n].reason
    table = format_table(report).splitlines()
    row = next(ln for ln in table if ln.startswith("reference "))
    assert row.split()[1:] == ["pass", "pass", "2/2"]
    book = format_gradebook(report).splitlines()
    assert book[0] == "student,future_index,relabel_goals,total,max,missing,flagged,seed,sandbox"
    assert f"reference,1,1,2,2,,,{report.seed},bubblewrap" in book


def test_grade_cli_json_on_a_non_course_file_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    other = tmp_path / "bob"
    other.mkdir()
    (other / "notes.ipynb").write_text("{}")
    assert main(["exercises", "grade", str(other / "notes.ipynb"), "--json", "--seed", "7"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["seed"], out["sandboxed"], out["run_all"]) == (7, True, False)
    [row] = out["grades"]
    assert (row["student"], row["notebook"], row["exercise"], row["status"]) == ("bob", "notes.ipynb", "?", "fail")
    assert row["reason"].startswith("not one of the course notebooks")
    assert main(["exercises", "grade", str(tmp_path / "missing.ipynb")]) == 2
    assert "no such notebook or folder" in capsys.readouterr().err
    for bad in ("0", "nan", "inf", "-3"):
        assert main(["exercises", "grade", str(other), "--timeout", bad]) == 2
        err = capsys.readouterr().err
        assert err.startswith("rbsl-lab: error: --timeout must be a positive number") and err.count("\n") == 1
    assert main(["exercises", "grade", str(other), "--workers", "0"]) == 2
    assert "--workers must be at least 1" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    for bad in ("/proc/x", str(tmp_path / "file")):
        assert main(["exercises", "grade", str(other), "--feedback", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "grading" not in err  # refused before any work


def test_grade_refuses_without_a_sandbox_unless_told(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    other = tmp_path / "bob"
    other.mkdir()
    (other / "notes.ipynb").write_text("{}")
    monkeypatch.setattr(sandbox, "bwrap_path", lambda: None)
    assert main(["exercises", "grade", str(other)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "apt-get install bubblewrap" in err and "--no-sandbox" in err
    assert main(["exercises", "grade", str(other), "--no-sandbox", "--csv"]) == 0
    captured = capsys.readouterr()
    assert "NONE (--no-sandbox)" in captured.out and "WITHOUT a sandbox" in captured.err


def test_list_fits_every_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["exercises", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    col = lines[0].index("exercise")
    assert any(ln.startswith("09_paper_vs_release ") for ln in lines)
    assert all(ln[col - 2 : col] == "  " and ln[col] != " " for ln in lines)


def test_default_grades_exercise_cells_and_definitions_run_all_runs_everything(tmp_path: Path) -> None:
    student = tmp_path / "sam"
    student.mkdir()
    nb = nbformat.read(str(notebooks_dir() / f"{QUICK}.ipynb"), as_version=4)
    # an untagged cell that breaks (as a figure might) and defines a helper the answer needs
    nb.cells.insert(
        5, nbformat.v4.new_code_cell("def plus_one(x):\n    return x + 1\n\nraise RuntimeError('the figure broke')")
    )
    cell = next(c for c in nb.cells if c.source.startswith("def future_index"))
    cell.source = (
        "def future_index(t, u_future, horizon):\n"
        "    return plus_one(t + np.floor(u_future * (horizon - t)).astype(np.int64))\n"
    )
    nbformat.write(nb, str(student / f"{QUICK}.ipynb"))
    # a function that needs a value computed by a cell the default mode does not run
    nora = tmp_path / "nora"
    nora.mkdir()
    nb = nbformat.read(str(notebooks_dir() / f"{QUICK}.ipynb"), as_version=4)
    cell = next(c for c in nb.cells if c.source.startswith("def future_index"))
    cell.source = (
        "def future_index(t, u_future, horizon):\n"
        "    return t + (safe_ep >= 0) + np.floor(u_future * (horizon - t)).astype(np.int64)\n"
    )
    nbformat.write(nb, str(nora / f"{QUICK}.ipynb"))
    fast = {(g.student, g.exercise): g for g in grade([student, nora], cell_timeout=60, workers=2).grades}
    assert fast["sam", "future_index"].status == "pass" and fast["sam", "relabel_goals"].status == "pass"
    assert fast["nora", "future_index"].status == "fail"
    assert "raised NameError" in fast["nora", "future_index"].reason
    assert fast["nora", "future_index"].reason.endswith(
        "(by default only the exercise and import cells, and the other cells' definitions, run)"
    )
    full = {(g.student, g.exercise): g for g in grade([student, nora], cell_timeout=60, run_all=True, workers=2).grades}
    assert full["sam", "future_index"].status == "fail"
    assert full["sam", "future_index"].reason == "cell 6 raised RuntimeError: the figure broke"
    assert full["nora", "future_index"].status == "pass"


def test_sandbox_limits_environment_and_file_system(monkeypatch: pytest.MonkeyPatch) -> None:
    if sandbox.bwrap_path() is None:
        pytest.skip("needs bubblewrap")
    import sys

    monkeypatch.setenv("RBSL_GRADING_TEST_SECRET", "hunter2")
    solutions = notebooks_dir() / f"{QUICK}.ipynb"  # the reference notebooks: outside the sandbox
    assert solutions.exists()
    probe = (
        "import json, os, resource, socket\n"
        "def can_write(p):\n"
        "    try:\n        open(p, 'w').close(); return True\n    except OSError:\n        return False\n"
        "out = {'uid': os.getuid(), 'cwd': os.getcwd(), 'secret': 'RBSL_GRADING_TEST_SECRET' in os.environ,\n"
        "       'env': sorted(os.environ), 'cpu': resource.getrlimit(resource.RLIMIT_CPU)[0],\n"
        "       'fsize': resource.getrlimit(resource.RLIMIT_FSIZE)[0],\n"
        "       'as': resource.getrlimit(resource.RLIMIT_AS)[0],\n"
        "       'copy': can_write('/student/x'), 'tmp': can_write('/tmp/x'), 'usr': can_write(os.__file__ + '.x'),\n"
        f"       'root': can_write('/x'), 'solutions': os.path.exists({str(solutions)!r}),\n"
        "       'home': os.path.exists('/home'),\n"
        "       'pids': sorted(int(p) for p in os.listdir('/proc') if p.isdigit())}\n"
        "try:\n    socket.create_connection(('127.0.0.1', 22), timeout=1); out['net'] = True\n"
        "except OSError:\n    out['net'] = False\n"
        "print(json.dumps(out))\n"
    )
    limits = sandbox.Limits(cpu_s=77, file_bytes=1 << 20)
    box = sandbox.Sandbox(None, [sys.executable, "-I", "-c", probe], limits=limits)
    try:
        assert box.proc.stdout is not None
        out = json.loads(box.proc.stdout.read())
        copy_written = (box.copy / "x").exists()
    finally:
        box.close()
    assert out["uid"] == sandbox.NOBODY and out["cwd"] == sandbox.INSIDE
    assert not out["secret"] and "HOME" in out["env"] and len(out["env"]) < 16
    assert (out["cpu"], out["fsize"], out["as"]) == (77, 1 << 20, limits.memory_bytes)
    assert out["copy"] and copy_written and out["tmp"]
    assert not out["usr"] and not out["root"] and not out["home"] and not out["net"]
    assert not out["solutions"]
    assert max(out["pids"]) < 10  # its own pid namespace
    assert not box.copy.exists()  # the copy is gone with the sandbox


def test_which_notebook_and_which_cells() -> None:
    from rbsl_lab.exercises.grading import notebook_id, select_cells

    nb = nbformat.read(str(notebooks_dir() / f"{QUICK}.ipynb"), as_version=4)
    assert notebook_id(nb, Path(f"{QUICK} (1).ipynb")) == QUICK  # a renamed copy: by its metadata
    nb.metadata["rbsl_lab"] = {"notebook": "06_switching"}
    assert notebook_id(nb, Path(f"{QUICK}.ipynb")) == QUICK  # the file name wins
    assert notebook_id(nb, Path("notes.ipynb")) == "06_switching"
    nb.metadata["rbsl_lab"] = {"notebook": "nonsense"}
    assert notebook_id(nb, Path("notes.ipynb")) is None
    nb.cells.append(nbformat.v4.new_code_cell("%time x = 1\nK = 3\nfig = make_figure()\ndef helper():\n    return K"))
    program = select_cells(nb, ["future_index", "relabel_goals"], run_all=False)
    full = [c["index"] for c in program.cells if c["full"]]
    code = [i + 1 for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    tagged = [i + 1 for i, c in enumerate(nb.cells) if set(c.metadata.get("tags", [])) & {"imports", "exercise"}]
    assert full == tagged  # the import cell and the two exercise cells
    last = program.cells[-1]
    assert not last["full"] and last["source"] == "K = 3\n\ndef helper():\n    return K"  # no figure, no magic
    assert {"future_index", "relabel_goals", "helper", "K"} <= program.defines
    assert "rbsl_lab.teaching.relabel_views" in program.imports
    every = select_cells(nb, ["future_index"], run_all=True)
    assert [c["index"] for c in every.cells] == code and all(c["full"] for c in every.cells)
