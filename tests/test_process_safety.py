"""One writer per run, sweeps that share roots, workers that die with their parent, clean Ctrl-C, atomic pairs.

These run the real command line in subprocesses (each in its own session, so every process it
starts can be found afterwards) on small smoke runs.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.cli import main
from rbsl_lab.data import load, save
from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.data.dataset import card_path
from rbsl_lab.run_state import RunLockedError, own_run, read_state
from rbsl_lab.runs import RunDirError, read_metrics
from rbsl_lab.sweep import plan, run_sweep
from rbsl_lab.workers import signals_held, tied_pool

SMOKE = ["--algo", "gcsl", "--task", "reach", "--mix", "0.5-0.5", "--preset", "smoke"]


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("data")
    save(collect(CollectConfig(task="reach", policy="expert", episodes=8, seed=0)), d / "reach_expert.npz")
    save(collect(CollectConfig(task="reach", policy="random", episodes=8, seed=1)), d / "reach_random.npz")
    return d


def _terminal_signals() -> None:
    # A command typed in a terminal has SIGINT at its default; one started by a background job
    # of a script (`cmd &`, nohup) inherits SIG_IGN, and Ctrl-C could not reach it at all.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def cli(*args: str, cwd: Path | None = None) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "rbsl_lab.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        cwd=cwd,
        preexec_fn=_terminal_signals,
    )


def session_processes(sid: int) -> list[int]:
    """Live processes of session ``sid`` (zombies excluded)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        rest = text[text.rindex(")") + 2 :].split()
        if int(rest[3]) == sid and rest[0] not in ("Z", "X"):
            found.append(int(stat.parent.name))
    return found


def wait_until(
    check: object, timeout: float = 120.0, proc: subprocess.Popen[str] | None = None, poll: float = 0.1
) -> None:
    deadline = time.monotonic() + timeout
    while not check():  # type: ignore[operator]
        assert time.monotonic() < deadline, "timed out"
        if proc is not None:
            assert proc.poll() is None, proc.communicate()
        time.sleep(poll)


def running(run_dir: Path, cycle: int = 1) -> bool:
    return (
        (run_dir / "status.json").exists()
        and read_state(run_dir).state == "running"
        and read_state(run_dir).cycle >= cycle
    )


def metric_keys(run_dir: Path) -> list[tuple[str, int]]:
    return [(m["kind"], m["cycle"]) for m in read_metrics(run_dir)]


def one_error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("rbsl-lab: error: "), err
    return lines[0]


# --- one writer per run directory ------------------------------------------------------------------


def test_claims_are_exclusive_across_threads(tmp_path: Path) -> None:
    barrier = threading.Barrier(8)
    won: list[int] = []
    refused: list[str] = []

    def claim(i: int) -> None:
        barrier.wait()
        try:
            with own_run(tmp_path, 6, "train"):
                won.append(i)
                time.sleep(0.3)  # hold it while the others try
        except RunLockedError as exc:
            refused.append(str(exc))

    threads = [threading.Thread(target=claim, args=(i,)) for i in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(won) == 1 and len(refused) == 7
    assert all(f"in use by process {os.getpid()}" in r for r in refused)
    assert read_state(tmp_path).state == "done"


def test_two_trains_into_one_directory(data_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    args = [*SMOKE, "--set", "cycles=200", "--set", "eval_every=100", "--data-dir", str(data_dir), "--out", str(out)]
    procs = [cli("train", *args) for _ in range(2)]
    results = [(p.pid, p.returncode, *p.communicate(timeout=180)) for p in procs]
    results = [(pid, p.returncode, o, e) for (pid, _, o, e), p in zip(results, procs, strict=True)]
    codes = sorted(r[1] for r in results)
    assert codes == [0, 2], results
    winner = next(r for r in results if r[1] == 0)
    loser = next(r for r in results if r[1] == 2)
    line = one_error_line(loser[3])
    assert f"in use by process {winner[0]}" in line or "already exists and is not empty" in line or "meanwhile" in line
    keys = metric_keys(out)
    assert len(keys) == len(set(keys)) and keys.count(("final", 200)) == 1
    assert read_state(out).state == "done" and read_state(out).pid == winner[0]


def test_resume_while_training_is_refused_and_leaves_the_log_whole(data_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "r"
    args = [*SMOKE, "--set", "cycles=3000", "--set", "eval_every=1000", "--data-dir", str(data_dir), "--out", str(out)]
    first = cli("train", *args)
    try:
        wait_until(lambda: running(out, 20), proc=first)
        second = cli("train", "--resume", str(out))
        _, err = second.communicate(timeout=120)
        assert second.returncode == 2
        assert f"in use by process {first.pid}" in one_error_line(err)
        assert read_state(out).pid == first.pid and read_state(out).state == "running"
    finally:
        first.send_signal(signal.SIGTERM)  # cancelled: resumable
        first.communicate(timeout=120)
    assert read_state(out).state == "cancelled"
    keys = metric_keys(out)
    assert len(keys) == len(set(keys)) and keys == sorted(keys, key=lambda k: k[1])


def test_two_sweeps_on_one_root_run_every_configuration_once(data_dir: Path, tmp_path: Path) -> None:
    root = tmp_path / "root"
    args = ["sweep", *"--algos gcsl --tasks reach --mixes 0.5-0.5 --seeds 0,1,2,3 --preset smoke".split()]
    args += ["--set", "cycles=40", "--workers", "1", "--data-dir", str(data_dir), "--out", str(root)]
    procs = [cli(*args) for _ in range(2)]
    outputs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outputs
    trained = [{ln.split("done: ")[1] for ln in out.splitlines() if ln.startswith("done: ")} for out, _ in outputs]
    dirs = sorted(str(p) for p in root.iterdir())
    assert len(dirs) == 4 and sorted(trained[0] | trained[1]) == dirs and not trained[0] & trained[1]
    for d in root.iterdir():
        record = json.loads((d / "status.json").read_text())
        assert (record["state"], record["command"], record["elapsed_before"]) == ("done", "train", 0.0)
        keys = metric_keys(d)
        assert len(keys) == len(set(keys)) and keys.count(("final", 40)) == 1


def test_a_sweep_grid_names_each_run_once(tmp_path: Path) -> None:
    items = plan(["gcsl", "gcsl"], ["reach"], ["0.10-0.90", "0.1-0.9"], [0, 0, 1], "smoke", "paper", tmp_path)
    assert [it.run_dir.name for it in items] == ["gcsl_reach_0.1-0.9_s0", "gcsl_reach_0.1-0.9_s1"]
    assert {it.cfg.mix for it in items} == {"0.1-0.9"}
    assert resolve_config("rbsl", "push", "1.0-0.0").mix == "1-0"


def test_the_local_pool_reports_a_failed_run_and_goes_on(data_dir: Path, tmp_path: Path) -> None:
    root = tmp_path / "root"
    args = [
        "sweep",
        "--algos",
        "gcsl",
        "--tasks",
        "reach,push",
        "--mixes",
        "0.5-0.5",
        "--seeds",
        "0",
        "--preset",
        "smoke",
    ]
    proc = cli(*args, "--workers", "2", "--data-dir", str(data_dir), "--out", str(root))
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 1
    assert (root / "gcsl_reach_0.5-0.5_s0" / "summary.json").exists()
    assert "ReachObstacle" in out
    summary = err[err.index("rbsl-lab: 1 of 2 runs failed") :].splitlines()
    assert (
        summary[1].startswith(f"  {root / 'gcsl_push_0.5-0.5_s0'}: ")
        and "push_expert.npz: no such dataset" in summary[1]
    )
    assert "Traceback" not in err


def test_in_process_sweep_reports_outcomes(data_dir: Path, tmp_path: Path, one_torch_thread: None) -> None:
    items = plan(["gcsl"], ["reach", "push"], ["0.5-0.5"], [0], "smoke", "paper", tmp_path)
    report = run_sweep(items, 1, data_dir)
    assert [(o.item.cfg.task, o.status) for o in report.outcomes] == [("reach", "done"), ("push", "failed")]
    assert report.failures[0].error.endswith("push_expert.npz: no such dataset (make it with 'rbsl-lab datasets make')")
    again = run_sweep(items, 1, data_dir)
    assert [o.status for o in again.outcomes] == ["skipped", "failed"] and not again.interrupted


def test_a_run_that_failed_before_its_first_checkpoint_does_not_block_a_rerun(
    data_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, one_torch_thread: None
) -> None:
    import rbsl_lab.train as train_mod

    cfg = resolve_config("gcsl", "reach", "0.5-0.5", preset="smoke")
    real = getattr(train_mod, "evaluate")  # noqa: B009 (train imports it; mypy sees no export)

    def broken(*args: object, **kwargs: object) -> None:
        raise MemoryError

    monkeypatch.setattr(train_mod, "evaluate", broken)
    with pytest.raises(MemoryError):
        train_mod.train(cfg, tmp_path / "r", data_dir)
    assert read_state(tmp_path / "r").state == "failed"  # readers see how it ended
    monkeypatch.setattr(train_mod, "evaluate", real)
    train_mod.train(cfg, tmp_path / "r", data_dir)  # the same --out again: replaces it
    assert read_state(tmp_path / "r").state == "done"
    assert metric_keys(tmp_path / "r").count(("final", 6)) == 1
    with pytest.raises(RunDirError, match="already exists and is not empty"):  # a finished run is kept
        train_mod.train(cfg, tmp_path / "r", data_dir)


def test_a_torn_last_metric_line_is_dropped_by_readers_and_by_resume(
    data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], one_torch_thread: None
) -> None:
    from rbsl_lab.train import resume, train

    cfg = resolve_config("wgcsl", "reach", "0.5-0.5", preset="smoke")
    with pytest.raises(KeyboardInterrupt):
        train(cfg, tmp_path / "r", data_dir, stop_after=4)
    kept = metric_keys(tmp_path / "r")
    with (tmp_path / "r" / "metrics.jsonl").open("a") as f:
        f.write('{"kind": "train", "cycle": 5, "loss/ac')  # a kill in the middle of a write
    assert metric_keys(tmp_path / "r") == kept
    assert main(["curve", str(tmp_path / "r")]) == 0
    assert "eval         3" in capsys.readouterr().out
    resume(tmp_path / "r", data_dir)
    keys = metric_keys(tmp_path / "r")
    assert len(keys) == len(set(keys)) and keys[-1] == ("final", 6)


def test_table_joins_two_spellings_of_one_mixture(tmp_path: Path) -> None:
    from rbsl_lab.results import aggregate

    metrics = {"eval/success": 0.5, "eval/cost_return": 1.0, "eval/recovery_frac": 0.0}
    rows = [
        {"task": "reach", "mix": mix, "algo": "rbsl", "seed": seed, "final": metrics, "best": {"metrics": metrics}}
        for seed, mix in enumerate(["0.10-0.90", "0.1-0.9"])
    ]
    cells = aggregate(rows)
    assert [(c.mix, c.seeds) for c in cells] == [("0.1-0.9", (0, 1))]


# --- workers die with their parent; Ctrl-C stops queued work --------------------------------------------


def _sweep(root: Path, data_dir: Path, seeds: str, cycles: int) -> subprocess.Popen[str]:
    args = ["sweep", "--algos", "gcsl", "--tasks", "reach", "--mixes", "0.5-0.5", "--seeds", seeds, "--preset", "smoke"]
    args += ["--set", f"cycles={cycles}", "--set", "eval_every=1000", "--workers", "2"]
    return cli(*args, "--data-dir", str(data_dir), "--out", str(root))


def test_a_sigkilled_sweep_leaves_no_process_and_its_runs_resumable(data_dir: Path, tmp_path: Path) -> None:
    root = tmp_path / "root"
    proc = _sweep(root, data_dir, "0,1,2", 3000)
    runs = [root / f"gcsl_reach_0.5-0.5_s{s}" for s in range(3)]
    try:
        wait_until(lambda: running(runs[0]) and running(runs[1]), proc=proc)
        assert len(session_processes(proc.pid)) >= 3  # the parent and its two workers
    finally:
        proc.kill()
        proc.communicate(timeout=60)
    wait_until(lambda: not session_processes(proc.pid), timeout=20)
    assert [read_state(r).state for r in runs[:2]] == ["interrupted", "interrupted"]
    assert not runs[2].exists()


def test_ctrl_c_stops_a_sweep_and_its_queued_runs(data_dir: Path, tmp_path: Path) -> None:
    root = tmp_path / "root"
    proc = _sweep(root, data_dir, "0,1,2,3", 3000)
    runs = [root / f"gcsl_reach_0.5-0.5_s{s}" for s in range(4)]
    wait_until(lambda: running(runs[0]) and running(runs[1]), proc=proc)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert "sweep interrupted: 2 running run(s) stopped (resumable), 2 queued run(s) not started" in err
    assert "Traceback" not in err
    assert [read_state(r).state for r in runs[:2]] == ["cancelled", "cancelled"]
    assert not runs[2].exists() and not runs[3].exists()
    wait_until(lambda: not session_processes(proc.pid), timeout=20)


@pytest.mark.parametrize("after", [0.0, 0.15, 1.0])
def test_ctrl_c_stops_a_parallel_collection(tmp_path: Path, after: float) -> None:
    """Ctrl-C while the workers are still starting (0 and 0.15 s) or collecting (1 s): one line.

    A worker hit while importing used to print a traceback from its bootstrap and die, which
    broke the pool; Python 3.11's executor then raised InvalidStateError in its manager thread.
    """
    out = tmp_path / "push.npz"
    proc = cli(
        "datasets",
        "make",
        "--task",
        "push",
        "--policy",
        "expert",
        "--episodes",
        "2000",
        "--workers",
        "2",
        "--out",
        str(out),
    )
    wait_until(lambda: len(session_processes(proc.pid)) >= 3, proc=proc, poll=0.005)  # the workers are born
    time.sleep(after)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=90)  # 2000 episodes would take minutes
    assert proc.returncode == 130 and err.strip().splitlines() == ["rbsl-lab: interrupted"], err
    assert list(tmp_path.iterdir()) == []
    wait_until(lambda: not session_processes(proc.pid), timeout=20)


def test_held_signals_are_delivered_after_the_block() -> None:
    # pytest started by a background job inherits SIGINT ignored: give it a terminal's handler
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            with signals_held():
                signal.raise_signal(signal.SIGINT)
                reached_the_end_of_the_block = True
        assert reached_the_end_of_the_block
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)


def _die_soon() -> None:
    time.sleep(0.5)
    os._exit(1)


def test_a_pool_that_breaks_after_a_cancel_raises_nothing_in_its_threads() -> None:
    """A worker dies abruptly (as after stop_pool's grace) while cancelled futures are pending.

    Python 3.11's manager thread then tried to fail the cancelled futures too and printed an
    InvalidStateError traceback from its thread.
    """
    errors: list[BaseException | None] = []
    previous = threading.excepthook
    threading.excepthook = lambda args: errors.append(args.exc_value)
    try:
        pool = tied_pool(1)
        futures = [pool.submit_task(_die_soon)] + [pool.submit_task(time.sleep, 0.01) for _ in range(8)]
        wait_until(lambda: futures[1].running(), timeout=60, poll=0.01)  # the first two are queued to the worker
        assert sum(f.cancel() for f in futures) == 7
        pool.shutdown(wait=True)
    finally:
        threading.excepthook = previous
    assert errors == []
    assert all(f.done() for f in futures)
    assert isinstance(futures[0].exception(), BrokenProcessPool)


def test_list_names_bad_cards_and_broken_links(
    data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    save(load(data_dir / "reach_expert.npz"), tmp_path / "good.npz")
    (tmp_path / "list.npz").write_bytes(b"x")
    (tmp_path / "list.json").write_text("[1, 2]")
    (tmp_path / "text.npz").write_bytes(b"x")
    (tmp_path / "text.json").write_text('{"task": 3, "episodes": "many", "success_rate": "high"}')
    (tmp_path / "gone.npz").symlink_to(tmp_path / "nowhere.npz")
    assert main(["datasets", "list", str(tmp_path)]) == 2  # every file is loaded: the bad ones are named (issue 24)
    captured = capsys.readouterr()
    out = {ln.split()[0]: ln for ln in captured.out.splitlines()[1:]}
    assert "fails to load: unreadable (a broken link?)" in out["gone.npz"]
    assert "fails to load: card: a card must be a JSON object" in out["list.npz"]
    assert "fails to load: card: the card lacks 'format'" in out["text.npz"]
    assert out["good.npz"].split()[1:4] == ["reach", "expert", "8"]
    assert captured.err.strip().splitlines() == [
        f"rbsl-lab: error: {tmp_path}: 3 of 4 .npz file(s) fail to load: gone.npz, list.npz, text.npz "
        "(reasons listed above)"
    ]


# --- the dataset pair ---------------------------------------------------------------------------------

_KILL_AT_RENAME = """
import os, signal, sys
from rbsl_lab.data import load, save
import rbsl_lab.data.dataset as dataset
new = load(sys.argv[1]).select(slice(0, 5))
calls = []
real = os.replace
def replace(a, b):
    calls.append(b)
    if len(calls) == int(sys.argv[3]):
        os.kill(os.getpid(), signal.SIGKILL)
    real(a, b)
dataset.os.replace = replace
save(new, sys.argv[2], force=True)
"""


@pytest.mark.parametrize("kill_at", [1, 2])
def test_a_force_write_killed_at_either_rename_loses_nothing(
    kill_at: int, data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = data_dir / "reach_expert.npz"
    out = tmp_path / "d.npz"
    save(load(src), out)
    old = (out.read_bytes(), card_path(out).read_bytes())
    proc = subprocess.run([sys.executable, "-c", _KILL_AT_RENAME, str(src), str(out), str(kill_at)], timeout=120)
    assert proc.returncode == -signal.SIGKILL
    pending = [p for p in tmp_path.iterdir() if p.name.endswith(".pending")]
    assert len(pending) == 1 and pending[0].name.startswith(".d.json.")
    assert main(["datasets", "list", str(tmp_path)]) == 0
    assert "a write of it was interrupted" in capsys.readouterr().out
    if kill_at == 1:  # before any rename: the old pair, untouched
        assert (out.read_bytes(), card_path(out).read_bytes()) == old
        assert load(out).n_episodes == 8  # and the dead writer's files are cleared
    else:  # between the renames: new arrays beside the old card, the new card pending
        assert out.read_bytes() != old[0] and card_path(out).read_bytes() == old[1]
        assert load(out).n_episodes == 5  # checked against the pending card, which is renamed into place
        assert json.loads(card_path(out).read_text())["episodes"] == 5
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.json", "d.npz"]
    assert main(["datasets", "list", str(tmp_path)]) == 0
    assert "interrupted" not in capsys.readouterr().out
