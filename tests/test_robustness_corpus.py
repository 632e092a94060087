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
