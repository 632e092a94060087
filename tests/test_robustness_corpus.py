"""Every bad input of tests/robustness_corpus.py: exit code 2, one error line, nothing on disk changed."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from robustness_corpus import CASES, Case

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.cli import main
from rbsl_lab.data import load, mix, save
from rbsl_lab.data.collect import CollectConfig, collect
from rbsl_lab.train import train

#: Cases also run through a real subprocess (the in-process run cannot show a traceback the
#: interpreter itself would print, or a crash).
SUBPROCESS_CASES = (
    "set-threads=100000",
    "resume-cfg-sizes",
    "info-huge-header",
    "mix-swapped",
    "out-under-file",
    "eval-ckpt-no-agent",
    # the newer commands (issue 24): MuJoCo reads MUJOCO_GL at its first import, which only a
    # fresh process shows; the others print no traceback and no HDF5 error stack either
    "render-mujoco-gl",
    "tour-mujoco-gl",
    "render-eval-half",
    "tradeoff-summary-json",
    "export-id-escape",
    "import-metadata-json",
    "list-all-bad",
)


@pytest.fixture(scope="module")
def base_ws(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Small Reach datasets, a finished smoke run, a smoke run stopped after cycle 4, a file, an empty folder."""
    import torch

    ws = tmp_path_factory.mktemp("ws")
    data = ws / "data"
    save(collect(CollectConfig(task="reach", policy="expert", episodes=8, seed=0)), data / "reach_expert.npz")
    save(collect(CollectConfig(task="reach", policy="random", episodes=8, seed=1)), data / "reach_random.npz")
    save(mix(load(data / "reach_expert.npz"), load(data / "reach_random.npz"), "0.5-0.5", 8), data / "reach_mix.npz")
    save(collect(CollectConfig(task="push", policy="random", episodes=2, seed=2)), data / "push_random.npz")
    threads = torch.get_num_threads()
    cfg = resolve_config("gcsl", "reach", "0.5-0.5", preset="smoke")
    train(cfg, ws / "run", data)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, ws / "part", data, stop_after=4)
    torch.set_num_threads(threads)
    (ws / "file.txt").write_text("a file\n")
    (ws / "empty").mkdir()
    return ws


def snapshot(root: Path) -> dict[str, object]:
    """Every entry below ``root``: files by their bytes, links by their targets, folders."""
    out: dict[str, object] = {}
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            path = Path(folder) / name
            rel = str(path.relative_to(root))
            if path.is_symlink():
                out[rel] = ("link", os.readlink(path))
            elif path.is_dir():
                out[rel] = "dir"
            else:
                out[rel] = path.read_bytes()
    return out


def prepare(case: Case, base: Path, tmp_path: Path) -> tuple[Path, list[str], str, dict[str, str]]:
    ws = tmp_path / "ws"
    shutil.copytree(base, ws, symlinks=True)
    if case.setup is not None:
        case.setup(ws)
    argv = [a.replace("{ws}", str(ws)) for a in case.argv]
    env = {k: v.replace("{ws}", str(ws)) for k, v in case.env}
    return ws, argv, case.expect.replace("{ws}", str(ws)), env


def test_the_corpus_is_large_and_its_names_unique() -> None:
    assert len(CASES) >= 150
    assert len({c.name for c in CASES}) == len(CASES)
    assert set(SUBPROCESS_CASES) <= {c.name for c in CASES}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_bad_input_is_one_line_and_changes_nothing(
    case: Case, base_ws: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    ws, argv, expect, env = prepare(case, base_ws, tmp_path)
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    before = snapshot(ws)
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code  # type: ignore[assignment]
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, (out, err)
    assert len(lines) == 1 and lines[0].startswith("rbsl-lab: error: "), err
    assert expect in lines[0]
    assert "Traceback" not in out + err
    assert snapshot(ws) == before


@pytest.mark.parametrize("name", SUBPROCESS_CASES)
def test_bad_input_in_a_real_process_prints_no_traceback(name: str, base_ws: Path, tmp_path: Path) -> None:
    case = next(c for c in CASES if c.name == name)
    ws, argv, expect, env = prepare(case, base_ws, tmp_path)
    before = snapshot(ws)
    proc = subprocess.run(
        [sys.executable, "-m", "rbsl_lab.cli", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        env={**os.environ, **env},
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
    assert proc.stderr.startswith("rbsl-lab: error: ") and expect in proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    assert snapshot(ws) == before


# --- a full disk under datasets export; litter of killed or failed writes (issue 24) ----------------


def _export_argv(ws: Path, root: Path) -> list[str]:
    return ["datasets", "export", str(ws / "data" / "reach_expert.npz"), "--format", "minari", "--out", str(root)]


def test_export_checks_the_free_space_first(
    base_ws: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A faithful fake of a nearly full disk: the free space the export reads is 1 KB."""
    import rbsl_lab.data.minari_io as minari_io

    ws = tmp_path / "ws"
    shutil.copytree(base_ws, ws, symlinks=True)
    before = snapshot(ws)
    monkeypatch.setattr(minari_io, "_free_bytes", lambda folder: 1000)
    assert main(_export_argv(ws, ws / "mx")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not enough free space" in err[0] and "nothing was written" in err[0], err
    assert snapshot(ws) == before


def _mount_tmpfs(folder: Path, size: str) -> bool:
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    folder.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)], capture_output=True)
    return proc.returncode == 0


def test_export_onto_a_full_disk_is_one_line_leaves_nothing_and_a_retry_works(base_ws: Path, tmp_path: Path) -> None:
    """A real full file system (a 3 MB tmpfs, root only): the free-space check is passed on purpose.

    So the Minari writer itself meets the full disk (HDF5 prints hundreds of error lines there
    and h5py crashes the writing process): the command must still give one line, exit 2, leave
    nothing on the disk, and a retry with room must succeed.
    """
    disk = tmp_path / "disk"
    if not _mount_tmpfs(disk, "3m"):
        pytest.skip("needs root and mount -t tmpfs")
    script = (
        "import sys; import rbsl_lab.data.minari_io as m; m._free_bytes = lambda folder: 10**12\n"
        "from rbsl_lab.cli import main; sys.exit(main(sys.argv[1:]))"
    )
    try:
        fill = disk / "fill"
        fill.write_bytes(b"\0" * (3 * 1024 * 1024 - 120 * 1024))  # 120 KB left: the dataset needs ~256 KB
        argv = _export_argv(base_ws, disk / "m")
        proc = subprocess.run([sys.executable, "-c", script, *argv], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 2, proc.stderr[-2000:]
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "no space left on the device" in lines[0] and str(disk / "m") in lines[0], lines
        assert sorted(p.name for p in disk.iterdir()) == ["fill"]
        fill.unlink()
        retry = [sys.executable, "-m", "rbsl_lab.cli", *argv]
        proc = subprocess.run(retry, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert (disk / "m" / "rbsl_lab" / "FetchReachObstacle" / "reach_expert-v0" / "data").is_dir()
        assert [p.name for p in (disk / "m").iterdir()] == ["rbsl_lab"]  # no temporary root left
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


def test_save_episodes_leaves_no_temporary_file_when_the_write_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rbsl_lab.train as train_module
    from rbsl_lab.evaluate import Evaluation

    def full_disk(arrays: object, path: Path) -> None:
        Path(path).write_bytes(b"PK\x03\x04 half")
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(train_module, "write_npz", full_disk)
    with pytest.raises(OSError, match="No space left"):
        train_module.save_episodes(tmp_path / "evals" / "final.npz", Evaluation(metrics={}, episodes={}))
    assert list((tmp_path / "evals").iterdir()) == []


def test_a_resume_clears_what_killed_writers_left(base_ws: Path, tmp_path: Path) -> None:
    ws = tmp_path / "ws"
    shutil.copytree(base_ws, ws, symlinks=True)
    part = ws / "part"
    litter = [part / "checkpoints" / ".latest.pt.999999.tmp", part / "evals" / ".cycle_000006.npz.tmp"]
    for path in litter:
        path.write_bytes(b"half a write")
    assert main(["train", "--resume", str(part)]) == 0
    assert (part / "summary.json").exists()
    assert [p for p in litter if p.exists()] == []
    assert sorted(p.name for p in (part / "checkpoints").iterdir()) == ["best.pt", "latest.pt"]
