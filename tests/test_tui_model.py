"""The app's pure parts: the run scanner, the queue's plan and the packaging of ``tui/``."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from tui_fixtures import make_gallery

from rbsl_lab.tui.model import RunScanner


def test_scanner_rereads_only_what_changed(tmp_path: Path) -> None:
    make_gallery(tmp_path)
    scanner = RunScanner(tmp_path)
    first = {r.key: r for r in scanner.scan()}
    run_dir = tmp_path / "gofar_reach_0.1-0.9_s0"
    with (run_dir / "metrics.jsonl").open("a") as f:
        f.write(json.dumps({"kind": "eval", "cycle": 6, "eval/success": 0.9, "eval/cost_return": 1.5}) + "\n")
    second = {r.key: r for r in scanner.scan()}
    assert first["gofar_reach_0.1-0.9_s0"].success == 0.5
    assert (second["gofar_reach_0.1-0.9_s0"].success, second["gofar_reach_0.1-0.9_s0"].eval_label) == (0.9, "cycle 6")
    assert {k: v for k, v in second.items() if k != "gofar_reach_0.1-0.9_s0"} == {
        k: v for k, v in first.items() if k != "gofar_reach_0.1-0.9_s0"
    }


@pytest.mark.slow
def test_wheel_ships_the_app_as_rbsl_lab_tui_and_it_runs_from_anywhere(tmp_path: Path) -> None:
    repo = Path(__file__).resolve().parents[1]
    src = tmp_path / "src"  # a copy: the build writes build/ and egg-info beside the sources
    for name in ("pyproject.toml", "setup.py", "README.md"):
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(repo / name, src / name)
    for name in ("rbsl_lab", "tui"):
        shutil.copytree(repo / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path),
         str(src)],
        capture_output=True, text=True, check=False, cwd=tmp_path,
    )  # fmt: skip
    assert build.returncode == 0, build.stderr
    (wheel,) = tmp_path.glob("rbsl_lab-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert not [n for n in names if n.startswith("tui/")]  # no top-level module named tui
    app_files = {n for n in names if n.startswith("rbsl_lab/tui/")}
    shipped = {
        f"rbsl_lab/tui/{p.relative_to(repo / 'tui')}" for p in (repo / "tui").rglob("*") if p.suffix in (".py", ".tcss")
    }
    assert shipped <= app_files
    assert "rbsl_lab/tui/screens/runs.tcss" in app_files and "rbsl_lab/cli/tui.py" in names
    # installed from the wheel, imported and run headless from another folder
    target = tmp_path / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert install.returncode == 0, install.stderr
    code = (
        "import asyncio, pathlib, rbsl_lab.tui\n"
        "from rbsl_lab.tui.app import RbslApp\n"
        "async def main():\n"
        "    app = RbslApp(pathlib.Path('runs'), refresh_interval=60, limit=1)\n"
        "    async with app.run_test(size=(80, 24)) as pilot:\n"
        "        await pilot.press('s')\n"
        "        await pilot.pause()\n"
        "        print(rbsl_lab.tui.__file__, type(app.screen).__name__)\n"
        "asyncio.run(main())\n"
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False, cwd=elsewhere, env=env
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == [str(target / "rbsl_lab" / "tui" / "__init__.py"), "SummaryScreen"]
    help_text = subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", "tui", "--help"], capture_output=True, text=True, check=False,
        cwd=elsewhere, env=env,
    )  # fmt: skip
    assert help_text.returncode == 0 and "--root" in help_text.stdout


def test_cli_tui_bad_flags_get_one_line(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    for args, message in (
        (["--refresh", "0"], "rbsl-lab: error: --refresh must be > 0 seconds, got 0.0"),
        (["--root", str(tmp_path / "file")], f"rbsl-lab: error: --root {tmp_path / 'file'}: not a directory"),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "rbsl_lab.cli", "tui", *args], capture_output=True, text=True, check=False
        )
        assert (proc.returncode, proc.stderr.strip().splitlines()) == (2, [message])


def test_form_small_preset_needs_the_cached_datasets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from rbsl_lab.data.cache import cache_dir
    from rbsl_lab.tui.plan import FormValues, check_form

    monkeypatch.setenv("RBSL_LAB_CACHE", str(tmp_path / "cache"))
    values = FormValues(algos="gcsl", tasks="push,reach", mixes="0.5-0.5", seeds="0", preset="small")
    checked = check_form(values, tmp_path / "runs")
    assert checked.runs == []
    message = checked.errors["preset"]
    assert "push_expert.npz, push_random.npz, reach_expert.npz, reach_random.npz" in message
    assert "rbsl-lab datasets cache --tasks push,reach" in message
    folder = cache_dir()
    folder.mkdir(parents=True)
    (folder / "push_expert.npz").write_bytes(b"")  # present is enough here; training checks the bytes
    expert_only = FormValues(algos="gcsl", tasks="push", mixes="1-0", seeds="0", preset="small")
    checked = check_form(expert_only, tmp_path / "runs")  # 1-0 reads the expert file only
    assert checked.errors == {}
    assert [r.argv[r.argv.index("--preset") + 1] for r in checked.runs] == ["small"]
    half = FormValues(algos="gcsl", tasks="push", mixes="1-0,0.5-0.5", seeds="0", preset="small")
    assert "lacks push_random.npz:" in check_form(half, tmp_path / "runs").errors["preset"]
    # another folder given with --data-dir: the cache is not consulted
    monkeypatch.setenv("RBSL_LAB_CACHE", str(tmp_path / "empty"))
    assert check_form(half, tmp_path / "runs", data_dir=tmp_path).errors == {}


def test_scan_lists_each_real_directory_once_with_links_inside_and_outside(tmp_path: Path) -> None:
    from tui_fixtures import make_run

    root = tmp_path / "runs"
    make_run(root, "rbsl", 0)
    make_run(root / "grid", "gcsl", 0)
    (root / "sub").mkdir()
    (root / "sub" / "up").symlink_to("..")  # a link back to the root: every run again, forever
    (root / "grid" / "again").symlink_to(root / "grid")
    outside = tmp_path / "elsewhere"
    make_run(outside, "wgcsl", 1)
    (root / "ext").symlink_to(outside)  # a link out of the root: followed, once
    (root / "ext2").symlink_to(outside)
    (outside / "back").symlink_to(root)
    keys = [r.key for r in RunScanner(root).scan()]
    assert keys == ["ext/wgcsl_reach_0.1-0.9_s1", "grid/gcsl_reach_0.1-0.9_s0", "rbsl_reach_0.1-0.9_s0"]
    # a root that is itself a link scans the same
    (tmp_path / "alias").symlink_to(root)
    assert len(RunScanner(tmp_path / "alias").scan()) == 3


def test_a_run_with_a_summary_is_done_even_if_its_owner_died_before_saying_so(tmp_path: Path) -> None:
    from tui_fixtures import make_run

    from rbsl_lab.run_state import read_state

    run_dir = make_run(tmp_path, "rbsl", 0)
    status = json.loads((run_dir / "status.json").read_text())
    for state in ("running", "cancelled", "interrupted"):  # a dead pid: the owner died after the summary
        (run_dir / "status.json").write_text(json.dumps({**status, "state": state, "cycle": 3, "ended": None}))
        st = read_state(run_dir)
        assert (st.state, st.error) == ("done", None)
        (row,) = RunScanner(tmp_path).scan()
        assert (row.state, row.progress, row.cycle, row.note) == ("done", 1.0, row.cycles, None)
    (run_dir / "summary.json").unlink()
    assert read_state(run_dir).state == "interrupted"


def test_a_done_run_with_a_damaged_log_shows_done_and_says_so(tmp_path: Path) -> None:
    from tui_fixtures import make_run

    run_dir = make_run(tmp_path, "rbsl", 0, curve=((0.3, 8.0), (0.6, 5.0), (0.85, 3.5)))
    metrics = run_dir / "metrics.jsonl"
    whole = metrics.read_bytes()
    metrics.write_bytes(whole[:-25])  # the last line cut short, as by a kill or a full disk
    (row,) = RunScanner(tmp_path).scan()
    assert (row.state, row.success, row.eval_label) == ("done", 0.85, "final")
    assert row.note == "log damaged: the last line of metrics.jsonl is cut short"
    metrics.write_bytes(whole + b"{not json\n")  # a whole line that does not parse: the summary still holds the results
    (row,) = RunScanner(tmp_path).scan()
    assert (row.state, row.success) == ("done", 0.85)
    assert row.note == "log damaged: metrics.jsonl unreadable (JSONDecodeError); the results come from summary.json"


def test_a_running_run_mid_write_is_not_damaged(tmp_path: Path) -> None:
    from tui_fixtures import make_run

    sleeper = subprocess.Popen(["sleep", "60"], start_new_session=True)
    try:
        from rbsl_lab.run_state import process_start_time

        run_dir = make_run(tmp_path, "gcsl", 0, "running", pid=sleeper.pid, pid_start=process_start_time(sleeper.pid))
        with (run_dir / "metrics.jsonl").open("a") as f:
            f.write('{"kind": "eval", "cyc')  # a write in progress
        (row,) = RunScanner(tmp_path).scan()
        assert (row.state, row.note, row.eval_label) == ("running", None, "cycle 4")
    finally:
        sleeper.kill()
        sleeper.wait()


def test_cli_tui_root_that_cannot_be_created_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("")
    for root, why in (("/proc/x", "No such file or directory"), (str(tmp_path / "file" / "runs"), "Not a directory")):
        proc = subprocess.run(
            [sys.executable, "-m", "rbsl_lab.cli", "tui", "--root", root], capture_output=True, text=True, check=False
        )
        assert (proc.returncode, proc.stderr.strip().splitlines()) == (
            2,
            [f"rbsl-lab: error: --root {root}: cannot be created ({why})"],
        )
        assert proc.stdout == ""


def test_cli_tui_creates_a_missing_root_and_says_so(tmp_path: Path) -> None:
    from rbsl_lab.cli.tui import _root

    root, notice = _root(str(tmp_path / "new" / "runs"))
    assert root.is_dir() and notice == f"{root.resolve()} did not exist: created it as the runs root"
    assert _root(str(root)) == (root, None)  # there already: nothing to say


def test_run_app_returns_the_apps_exit_status(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rbsl_lab.tui
    from rbsl_lab.tui.app import RbslApp

    def crash(self: RbslApp) -> None:
        self._return_code = 1  # as Textual's handler of an unhandled exception leaves it

    monkeypatch.setattr(RbslApp, "run", crash)
    assert rbsl_lab.tui.run_app(tmp_path) == 1
    monkeypatch.setattr(RbslApp, "run", lambda self: None)
    assert rbsl_lab.tui.run_app(tmp_path) == 0


def test_cli_tui_help_says_what_the_app_is_and_its_keys() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", "tui", "--help"], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0
    assert "The terminal app: launch, watch and compare training runs." in proc.stdout
    assert "main keys:" in proc.stdout
    for key in ("n ", "enter", "c / r", "e / v", "s / d", "f1 or ?", "ctrl+p", "ctrl+q"):
        assert f"\n  {key}" in proc.stdout or f"  {key}" in proc.stdout, key


def test_a_run_that_cannot_start_is_failed_with_one_line(tmp_path: Path) -> None:
    from rbsl_lab.tui.launcher import Launcher

    (tmp_path / "file").write_text("")
    root = tmp_path / "file" / "runs"  # its log folder cannot be made
    launcher = Launcher(root, 2)
    jobs = [launcher.submit(root / name, ["train"], "train") for name in ("a", "b")]
    assert launcher.pump() == jobs
    for job in jobs:
        assert (job.state, job.proc) == ("exited", None)
        assert job.error_line() == f"cannot start the run: {root}/.rbsl-tui/logs: Not a directory"
    assert launcher.queued() == [] and launcher.active() == []


def test_the_evaluation_history_reads_each_kept_record_and_names_a_bad_one(tmp_path: Path) -> None:
    from rbsl_lab.tui.evaluation import HISTORY_DIR, label, read_history

    assert read_history(tmp_path) == []  # none kept yet
    folder = tmp_path / HISTORY_DIR
    folder.mkdir(parents=True)
    record = {"episodes": 20, "limit_asked": 0.5, "no_recovery": True, "final": {"cycle": 6}, "best": {"cycle": 2}}
    (folder / "20261222T100000Z-1.json").write_text(json.dumps(record))
    (folder / "20261222T110000Z-2.json").write_text('{"final": ')  # cut short
    (folder / ".20261222T120000Z-3.json.4.tmp").write_text("{}")  # a write in progress: not a record yet
    good, bad = read_history(tmp_path)
    assert good.record == record and label(record) == "eval 20 ep, l=0.5, pi_g only"
    assert (bad.record, bad.error) == (None, f"{bad.path}: unreadable (JSONDecodeError)")
