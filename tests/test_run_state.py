"""The run directory's state file: lock, heartbeat, and each way a run can end."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from rbsl_lab import run_state
from rbsl_lab.algos.config import resolve_config
from rbsl_lab.run_state import RunLockedError, own_run, process_start_time, read_state
from rbsl_lab.runs import read_metrics
from rbsl_lab.train import resume, train


def cli(*args: str, **kw: Any) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "rbsl_lab.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kw,
    )


def write_record(run_dir: Path, **fields: object) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    record = {"state": "running", "host": socket.gethostname(), "cycle": 2, "cycles": 6, "started": time.time()}
    record.update(fields)
    (run_dir / "status.json").write_text(json.dumps(record))
    (run_dir / "config.json").write_text("{}")


def dead_pid() -> int:
    proc = subprocess.Popen(["true"])
    proc.wait()
    return proc.pid


def test_finished_run_is_done_with_its_cycles(tmp_path: Path, one_torch_thread: None) -> None:
    cfg = resolve_config("gcsl", "reach", "0.5-0.5", preset="smoke")
    train(cfg, tmp_path / "r")
    st = read_state(tmp_path / "r")
    assert (st.state, st.cycle, st.cycles, st.progress, st.error) == ("done", 6, 6, 1.0, None)
    assert st.pid == os.getpid()
    assert st.elapsed > 0


def test_interrupted_then_resumed_and_a_failure_line(
    tmp_path: Path, one_torch_thread: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = resolve_config("wgcsl", "reach", "0.5-0.5", preset="smoke")
    with pytest.raises(KeyboardInterrupt):
        train(cfg, tmp_path / "r", stop_after=4)
    st = read_state(tmp_path / "r")
    assert (st.state, st.cycle) == ("interrupted", 4)
    first = st.elapsed
    resume(tmp_path / "r")
    st = read_state(tmp_path / "r")
    assert (st.state, st.cycle, st.record["command"]) == ("done", 6, "resume")
    assert st.elapsed > first  # both sessions count

    import rbsl_lab.train as train_mod

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("evaluation broke\nsecond line")

    monkeypatch.setattr(train_mod, "evaluate", broken)
    with pytest.raises(RuntimeError):
        train(cfg, tmp_path / "f")
    st = read_state(tmp_path / "f")
    assert (st.state, st.error, st.cycle) == ("failed", "RuntimeError: evaluation broke", 2)  # it broke in cycle 3


def test_owner_gone_or_pid_reused_reads_interrupted(tmp_path: Path) -> None:
    write_record(tmp_path / "a", pid=dead_pid(), pid_start=1)
    assert read_state(tmp_path / "a").state == "interrupted"
    # our own pid, but written by a process that started at another time: a recycled pid
    mine = process_start_time(os.getpid())
    assert mine is not None and mine > 0
    write_record(tmp_path / "b", pid=os.getpid(), pid_start=mine + 1)
    assert read_state(tmp_path / "b").state == "interrupted"
    write_record(tmp_path / "c", pid=os.getpid(), pid_start=mine)
    assert read_state(tmp_path / "c").state == "running"
    # another host: the heartbeat decides
    now = time.time()
    write_record(tmp_path / "d", pid=1, host="elsewhere", heartbeat=now - run_state.STALE_SECONDS - 1)
    assert read_state(tmp_path / "d", now).state == "interrupted"
    write_record(tmp_path / "e", pid=1, host="elsewhere", heartbeat=now - 1)
    assert read_state(tmp_path / "e", now).state == "running"


def test_unreadable_and_legacy_directories(tmp_path: Path) -> None:
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "status.json").write_text("{not json")
    st = read_state(tmp_path / "bad")
    assert st.state == "unreadable" and "status.json: unreadable (JSONDecodeError)" in str(st.error)
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "config.json").write_text("{}")
    assert read_state(tmp_path / "old").state == "interrupted"
    (tmp_path / "old" / "summary.json").write_text("{}")
    assert read_state(tmp_path / "old").state == "done"
    (tmp_path / "empty").mkdir()
    assert read_state(tmp_path / "empty").state == "unreadable"


def test_claim_is_exclusive_and_takes_over_a_dead_owner(tmp_path: Path) -> None:
    sleeper = subprocess.Popen(["sleep", "30"])
    try:
        write_record(tmp_path, pid=sleeper.pid, pid_start=process_start_time(sleeper.pid))
        with pytest.raises(RunLockedError, match=f"in use by process {sleeper.pid}"), own_run(tmp_path, 6, "resume"):
            pass
        assert json.loads((tmp_path / "status.json").read_text())["pid"] == sleeper.pid  # untouched
    finally:
        sleeper.kill()
        sleeper.wait()
    # the owner is gone: the claim takes the file over and counts the dead session's time
    with own_run(tmp_path, 6, "resume", start_cycle=2) as owner:
        owner.beat(3)
        assert read_state(tmp_path).state == "running"
    st = read_state(tmp_path)
    assert (st.state, st.cycle, st.pid) == ("done", 3, os.getpid())
    assert st.record["elapsed_before"] >= 0
    assert not list(tmp_path.glob(".status.json*"))  # no temporary or stale files left


def test_cli_second_writer_gets_one_line_and_exit_2(tmp_path: Path) -> None:
    sleeper = subprocess.Popen(["sleep", "30"])
    try:
        write_record(tmp_path / "r", pid=sleeper.pid, pid_start=process_start_time(sleeper.pid))
        (tmp_path / "r" / "config.json").write_text(
            json.dumps(resolve_config("gcsl", "reach", "0.5-0.5", preset="smoke").to_dict())
        )
        proc = cli("train", "--resume", str(tmp_path / "r"))
        _, err = proc.communicate(timeout=120)
    finally:
        sleeper.kill()
        sleeper.wait()
    assert proc.returncode == 2
    assert err.strip().splitlines() == [
        f"rbsl-lab: error: {tmp_path / 'r'}: in use by process {sleeper.pid} on {socket.gethostname()} "
        "(cycle 2 of 6); wait for it or cancel it"
    ]


@pytest.mark.slow
def test_sigterm_cancels_cleanly_and_the_run_resumes(tmp_path: Path) -> None:
    run_dir = tmp_path / "r"
    args = ["--algo", "gcsl", "--task", "reach", "--mix", "0.5-0.5", "--preset", "smoke"]
    proc = cli("train", *args, "--set", "cycles=300", "--set", "eval_every=25", "--out", str(run_dir))
    deadline = time.monotonic() + 120
    while read_state(run_dir).cycle < 30 if (run_dir / "status.json").exists() else True:
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.1)
    assert run_state.cancel_run(run_dir) == proc.pid
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert "cancelled (SIGTERM)" in err
    st = read_state(run_dir)
    assert (st.state, st.error) == ("cancelled", "cancelled (SIGTERM)")
    with pytest.raises(RunLockedError, match="no running owner"):
        run_state.cancel_run(run_dir)
    proc = cli("train", "--resume", str(run_dir))
    proc.communicate(timeout=120)
    assert proc.returncode == 0
    assert read_state(run_dir).state == "done"
    finals = [m for m in read_metrics(run_dir) if m["kind"] == "final"]
    assert len(finals) == 1 and finals[0]["cycle"] == 300


def test_a_sigterm_turned_into_another_error_still_ends_cancelled(tmp_path: Path) -> None:
    import signal

    run_dir = tmp_path / "r"
    run_dir.mkdir()
    with pytest.raises(run_state.RunCancelled), own_run(run_dir, 10, "train"):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler raises in here
        except run_state.RunCancelled as exc:  # as an extension module's import turns it into its own error
            raise ImportError("initialization failed") from exc
    st = read_state(run_dir)
    assert (st.state, st.error) == ("cancelled", "cancelled (SIGTERM)")
    with pytest.raises(ValueError, match="boom"), own_run(run_dir, 10, "resume"):  # without SIGTERM: failed
        raise ValueError("boom")
    assert (read_state(run_dir).state, read_state(run_dir).error) == ("failed", "ValueError: boom")
