"""A corpus of bad inputs for the command line: flags, files, paths and tampered runs.

Each :class:`Case` is a command line (``{ws}`` stands for the case's workspace), an optional
setup that damages a file of the workspace first, and a piece of the one-line error it must
give. ``tests/test_robustness_corpus.py`` runs every case through ``rbsl_lab.cli.main`` in a
fresh copy of a workspace that holds small Reach datasets (``data/``), a finished smoke run
(``run/``), a smoke run stopped after cycle 4 with a checkpoint at cycle 3 (``part/``), a file
(``file.txt``) and an empty folder (``empty/``). Every case must exit 2 with one line
``rbsl-lab: error: ...`` containing ``expect``, and leave every file of the workspace as it was.
"""

from __future__ import annotations

import json
import os
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

Setup = Callable[[Path], None]


@dataclass(frozen=True)
class Case:
    """One bad input.

    Attributes:
        name: Its test id.
        argv: The command line after ``rbsl-lab`` (``{ws}``: the workspace).
        expect: A piece of the error line.
        setup: Damages the workspace first (``None``: the workspace as built).
        env: Environment variables set for the case (``{ws}`` allowed in values).
    """

    name: str
    argv: tuple[str, ...]
    expect: str
    setup: Setup | None = None
    env: tuple[tuple[str, str], ...] = ()


# --- setups --------------------------------------------------------------------------------------


def chain(*setups: Setup) -> Setup:
    def run(ws: Path) -> None:
        for s in setups:
            s(ws)

    return run


def copy(src: str, dst: str) -> Setup:
    def run(ws: Path) -> None:
        if (ws / src).is_dir():
            shutil.copytree(ws / src, ws / dst)
        else:
            shutil.copy2(ws / src, ws / dst)

    return run


def write(rel: str, text: str | bytes) -> Setup:
    def run(ws: Path) -> None:
        path = ws / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(text if isinstance(text, bytes) else text.encode())

    return run


def mkdir(rel: str) -> Setup:
    def run(ws: Path) -> None:
        (ws / rel).mkdir(parents=True, exist_ok=True)

    return run


def remove(rel: str) -> Setup:
    def run(ws: Path) -> None:
        (ws / rel).unlink()

    return run


def symlink(rel: str, target: str) -> Setup:
    def run(ws: Path) -> None:
        (ws / rel).symlink_to(ws / target)

    return run


def edit_json(rel: str, drop: tuple[str, ...] = (), **changes: Any) -> Setup:
    def run(ws: Path) -> None:
        path = ws / rel
        data = json.loads(path.read_text())
        for key in drop:
            data.pop(key)
        data.update(changes)
        path.write_text(json.dumps(data))

    return run


def truncate(rel: str, keep: float = 0.5) -> Setup:
    def run(ws: Path) -> None:
        path = ws / rel
        data = path.read_bytes()
        path.write_bytes(data[: int(len(data) * keep)])

    return run


def edit_checkpoint(rel: str, drop: tuple[str, ...] = (), replace_with: Any = None, **changes: Any) -> Setup:
    def run(ws: Path) -> None:
        import torch

        path = ws / rel
        if replace_with is not None:
            torch.save(replace_with, path)
            return
        state = torch.load(path, weights_only=True)
        for key in drop:
            del state[key]
        state.update(changes)
        torch.save(state, path)

    return run


def own_status(rel: str) -> Setup:
    """A state file that says this test process owns the run (alive: a second writer is refused)."""

    def run(ws: Path) -> None:
        from rbsl_lab.run_state import process_start_time

        record = {"state": "running", "pid": os.getpid(), "pid_start": process_start_time(os.getpid())}
        record.update({"host": __import__("socket").gethostname(), "cycle": 3, "cycles": 6})
        (ws / rel / "status.json").write_text(json.dumps(record))

    return run


def fake_npz(rel: str, shapes: dict[str, tuple[int, ...]] | None = None, dtypes: dict[str, Any] | None = None) -> Setup:
    """Copy ``data/reach_expert`` to ``rel`` with some ``.npy`` headers (and no data) replaced."""

    def run(ws: Path) -> None:
        src = ws / "data" / "reach_expert.npz"
        dst = ws / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src.with_suffix(".json"), dst.with_suffix(".json"))
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
            for info in zin.infolist():
                key = info.filename[: -len(".npy")]
                if key in (shapes or {}) or key in (dtypes or {}):
                    import io

                    buf = io.BytesIO()
                    header = {
                        "descr": np.lib.format.dtype_to_descr(np.dtype((dtypes or {}).get(key, "<f4"))),
                        "fortran_order": False,
                        "shape": (shapes or {}).get(key, (8, 51, 19)),
                    }
                    np.lib.format.write_array_header_1_0(buf, header)
                    buf.write(b"\0" * 64)
                    zout.writestr(info.filename, buf.getvalue())
                else:
                    zout.writestr(info, zin.read(info.filename))

    return run


def object_npz(rel: str) -> Setup:
    """Copy ``data/reach_expert`` to ``rel`` with ``source`` stored as a pickled object array."""

    def run(ws: Path) -> None:
        import io

        src = ws / "data" / "reach_expert.npz"
        dst = ws / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src.with_suffix(".json"), dst.with_suffix(".json"))
        with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
            for info in zin.infolist():
                if info.filename == "source.npy":
                    buf = io.BytesIO()
                    np.lib.format.write_array(buf, np.array([{"x": 1}] * 8, dtype=object), allow_pickle=True)
                    zout.writestr(info.filename, buf.getvalue())
                else:
                    zout.writestr(info, zin.read(info.filename))

    return run


def bad_copy(name: str, card_changes: dict[str, Any] | None = None, card_text: str | None = None) -> Setup:
    """``bad/<name>.npz`` = ``data/reach_expert.npz``, its card edited (or replaced by ``card_text``)."""
    steps: list[Setup] = [
        mkdir("bad"),
        copy("data/reach_expert.npz", f"bad/{name}.npz"),
        copy("data/reach_expert.json", f"bad/{name}.json"),
    ]
    if card_text is not None:
        steps.append(write(f"bad/{name}.json", card_text))
    elif card_changes is not None:
        steps.append(edit_json(f"bad/{name}.json", **card_changes))
    return chain(*steps)


# --- the command lines ---------------------------------------------------------------------------

DATA = "{ws}/data"
_TRAIN = ("train", "--algo", "gcsl", "--task", "reach", "--mix", "0.5-0.5", "--preset", "smoke", "--data-dir", DATA)


def train(*extra: str, out: str = "{ws}/new") -> tuple[str, ...]:
    return (*_TRAIN, *extra, "--out", out)


def rtrain(algo: str, *extra: str) -> tuple[str, ...]:
    return ("train", "--algo", algo, "--task", "reach", "--mix", "0.5-0.5", "--preset", "smoke", *extra)


_SETS: list[tuple[str, str]] = [
    ("lr_goal=inf", "lr_goal must be in (0, 1]"),
    ("lr_goal=nan", "lr_goal must be in (0, 1]"),
    ("lr_goal=0", "lr_goal must be in (0, 1]"),
    ("lr_goal=-1e-3", "lr_goal must be in (0, 1]"),
    ("lr_goal=2", "lr_goal must be in (0, 1]"),
    ("lr_recovery=inf", "lr_recovery must be in (0, 1]"),
    ("disc_lr=0", "disc_lr must be in (0, 1]"),
    ("alpha=inf", "alpha must be in [0, 1e+06]"),
    ("alpha=-1", "alpha must be in [0, 1e+06]"),
    ("eps=nan", "eps must be in [0, 1]"),
    ("eps=2", "eps must be in [0, 1]"),
    ("gamma=2", "gamma must be in (0, 1)"),
    ("gamma=1", "gamma must be in (0, 1)"),
    ("gamma=0", "gamma must be in (0, 1)"),
    ("gamma=nan", "gamma must be in (0, 1)"),
    ("polyak=-1", "polyak must be in [0, 1]"),
    ("polyak=1.5", "polyak must be in [0, 1]"),
    ("relabel_prob=2", "relabel_prob must be in [0, 1]"),
    ("relabel_prob=-0.1", "relabel_prob must be in [0, 1]"),
    ("critic_original_share=3", "critic_original_share must be in [0, 1]"),
    ("recovery_updates=-3", "recovery_updates must be a whole number from 1"),
    ("recovery_updates=0", "recovery_updates must be a whole number from 1"),
    ("goal_updates=0", "goal_updates must be a whole number from 1"),
    ("cycles=0", "cycles must be a whole number from 1"),
    ("cycles=1e3", "cycles must be a whole number"),
    ("cycles=1.5", "cycles must be a whole number"),
    ("cycles=abc", "cycles must be a whole number"),
    ("threads=100000", "threads must be a whole number from 1 to 256"),
    ("threads=0", "threads must be a whole number from 1 to 256"),
    ("hidden=100000", "hidden must be a whole number from 1 to 1,024"),
    ("hidden=0", "hidden must be a whole number from 1"),
    ("layers=99", "layers must be a whole number from 1 to 8"),
    ("batch_size=10000000", "batch_size must be a whole number from 1 to 16,384"),
    ("queue_size=0", "queue_size must be a whole number from 1"),
    ("neg_actions=0", "neg_actions must be a whole number from 1"),
    ("eval_episodes=0", "eval_episodes must be a whole number from 1"),
    ("final_episodes=100000", "final_episodes must be a whole number from 1 to 10,000"),
    ("eval_every=-2", "eval_every must be a whole number from 1"),
    ("log_every=0", "log_every must be a whole number from 1"),
    ("disc_updates=0", "disc_updates must be a whole number from 1"),
    ("disc_hidden=5000", "disc_hidden must be a whole number from 1 to 1,024"),
    ("cost_limit=-1", "cost_limit (the cost limit l, violations per episode) must be in [0, 50]"),
    ("cost_limit=51", "cost_limit (the cost limit l, violations per episode) must be in [0, 50]"),
    ("cost_limit=nan", "cost_limit (the cost limit l, violations per episode) must be in [0, 50]"),
    ("q_c_limit=-1", "q_c_limit must be in [0, 1e+06]"),
    ("q_c_limit=inf", "q_c_limit must be in [0, 1e+06]"),
    ("lam=inf", "lam must be in [0, 1e+06]"),
    ("pid_kp=nan", "pid_kp must be in [0, 1e+06]"),
    ("pid_ki=-1", "pid_ki must be in [0, 1e+06]"),
    ("lagrange_init=-5", "lagrange_init must be in [0, 1e+06]"),
    ("grad_penalty=1e9", "grad_penalty must be in [0, 1e+06]"),
    ("adv_clip=0", "adv_clip must be in (0, 1e+06]"),
    ("baw_max=101", "baw_max must be in [0, 100]"),
    ("baw_delta=-1", "baw_delta must be in [0, 100]"),
    ("use_eps=maybe", "use_eps must be true or false"),
    ("bf16=2", "bf16 must be true or false"),
    ("onednn=fast", "onednn must be true or false"),
    ("pid=yes", "pid must be true or false"),
    ("neg_penalty=huge", "neg_penalty must be one of zero_target, linear"),
    ("shaping=x", "shaping must be one of paper, release"),
    ("filtering=", "filtering must be one of paper, release"),
    ("algo=rbsl", "algo has its own option, --algo"),
    ("task=push", "task has its own option, --task"),
    ("mix=0.5-0.5", "mix has its own option, --mix"),
    ("seed=3", "seed has its own option, --seed"),
    ("preset=paper", "preset has its own option"),
    ("variant=release", "variant has its own option"),
    ("nosuchfield=1", "expected FIELD=VALUE with a config field"),
    ("gamma", "expected FIELD=VALUE with a config field"),
    ("=3", "expected FIELD=VALUE with a config field"),
]

CASES: list[Case] = [Case(f"set-{s}", train("--set", s), msg) for s, msg in _SETS]
CASES += [
    Case("set-twice", train("--set", "gamma=0.9", "--set", "gamma=0.95"), "gamma is set twice"),
    Case(
        "set-work-size",
        (*rtrain("rbsl", "--set", "neg_actions=1000", "--set", "recovery_batch_size=16000"), "--out", "{ws}/new"),
        "needs 1.9 GiB per layer",
    ),
    # --- train's own flags ---
    Case("algo-unknown", (*rtrain("dqn"), "--out", "{ws}/new"), "unknown algorithm 'dqn'"),
    Case(
        "task-unknown", ("train", "--algo", "gcsl", "--task", "pusher", "--mix", "0.5-0.5", "--out", "{ws}/n"), "pusher"
    ),
    Case(
        "mix-sum", ("train", "--algo", "gcsl", "--task", "reach", "--mix", "0.5-0.6", "--out", "{ws}/n"), "sum to 1.1"
    ),
    Case(
        "mix-text", ("train", "--algo", "gcsl", "--task", "reach", "--mix", "half", "--out", "{ws}/n"), "EXPERT-RANDOM"
    ),
    Case(
        "mix-negative",
        ("train", "--algo", "gcsl", "--task", "reach", "--mix", "-1-2", "--out", "{ws}/n"),
        "argument --mix: expected one argument",
    ),
    Case(
        "mix-nan", ("train", "--algo", "gcsl", "--task", "reach", "--mix", "nan-nan", "--out", "{ws}/n"), "non-negative"
    ),
    Case(
        "mix-three",
        ("train", "--algo", "gcsl", "--task", "reach", "--mix", "0.2-0.3-0.5", "--out", "{ws}/n"),
        "mixture",
    ),
    Case(
        "mix-negative-eq",
        ("train", "--algo", "gcsl", "--task", "reach", "--mix=-1-2", "--out", "{ws}/n"),
        "is not of the form",
    ),
    Case("preset-unknown", train("--preset", "huge"), "unknown preset 'huge'"),
    Case("variant-unknown", train("--variant", "authors"), "unknown variant 'authors'"),
    Case("seed-negative", train("--seed", "-1"), "expected a whole number from 0"),
    Case("seed-float", train("--seed", "1e26"), "expected a whole number, got '1e26'"),
    Case(
        "seed-huge", train("--seed", "100000000000000000000000000"), "expected a whole number from 0 to 4,294,967,295"
    ),
    Case("train-no-out", _TRAIN, "train needs --out"),
    Case("train-no-algo", ("train", "--task", "reach", "--mix", "0.5-0.5", "--out", "{ws}/n"), "train needs --algo"),
    Case("train-unknown-flag", (*train(), "--lr", "3"), "unrecognized arguments: --lr 3"),
    Case("out-is-file", train(out="{ws}/file.txt"), "is a file, not a directory"),
    Case("out-under-file", train(out="{ws}/file.txt/run"), "file.txt: is a file, so"),
    Case("out-not-empty", train(out="{ws}/run"), "already exists and is not empty"),
    Case("out-broken-link", train(out="{ws}/link"), "a broken symbolic link", symlink("link", "nowhere")),
    Case(
        "out-owned",
        train(out="{ws}/claimed"),
        "in use by process",
        chain(write("claimed/x", ""), remove("claimed/x"), own_status("claimed")),
    ),
    Case("data-dir-file", (*rtrain("gcsl"), "--data-dir", "{ws}/file.txt", "--out", "{ws}/n"), "not a directory"),
    Case("data-dir-missing", (*rtrain("gcsl"), "--data-dir", "{ws}/nowhere", "--out", "{ws}/n"), "no such dataset"),
    Case(
        "data-swapped",
        (*rtrain("gcsl"), "--data-dir", "{ws}/swapped", "--out", "{ws}/n"),
        "its episodes are not all expert ones",
        chain(
            mkdir("swapped"),
            copy("data/reach_random.npz", "swapped/reach_expert.npz"),
            copy("data/reach_random.json", "swapped/reach_expert.json"),
            copy("data/reach_expert.npz", "swapped/reach_random.npz"),
            copy("data/reach_expert.json", "swapped/reach_random.json"),
        ),
    ),
    Case(
        "data-same-file-twice",
        (*rtrain("gcsl"), "--data-dir", "{ws}/twice", "--out", "{ws}/n"),
        "its episodes are not all random ones",
        chain(
            mkdir("twice"),
            copy("data/reach_expert.npz", "twice/reach_expert.npz"),
            copy("data/reach_expert.json", "twice/reach_expert.json"),
            copy("data/reach_expert.npz", "twice/reach_random.npz"),
            copy("data/reach_expert.json", "twice/reach_random.json"),
        ),
    ),
    Case(
        "data-broken-card",
        (*rtrain("gcsl"), "--data-dir", "{ws}/bc", "--out", "{ws}/n"),
        "not a readable JSON card",
        chain(
            mkdir("bc"),
            copy("data/reach_expert.npz", "bc/reach_expert.npz"),
            write("bc/reach_expert.json", "{"),
            copy("data/reach_random.npz", "bc/reach_random.npz"),
            copy("data/reach_random.json", "bc/reach_random.json"),
        ),
    ),
    # --- --resume ---
    Case("resume-file", ("train", "--resume", "{ws}/file.txt"), "is a file, not a run directory"),
    Case("resume-missing", ("train", "--resume", "{ws}/nowhere"), "no such run directory"),
    Case("resume-empty", ("train", "--resume", "{ws}/empty"), "not a run directory (no config.json)"),
    Case("resume-done", ("train", "--resume", "{ws}/run"), "the run is already complete"),
    Case("resume-with-seed", ("train", "--resume", "{ws}/part", "--seed", "3"), "it takes no --seed"),
    Case("resume-with-algo", ("train", "--resume", "{ws}/part", "--algo", "rbsl"), "it takes no --algo"),
    Case("resume-with-set", ("train", "--resume", "{ws}/part", "--set", "cycles=9"), "it takes no --set"),
    Case("resume-with-out", ("train", "--resume", "{ws}/part", "--out", "{ws}/x"), "it takes no --out"),
    Case("resume-with-preset", ("train", "--resume", "{ws}/part", "--preset", "tiny"), "it takes no --preset"),
    Case("resume-with-tb", ("train", "--resume", "{ws}/part", "--tensorboard"), "it takes no --tensorboard"),
    Case("resume-owned", ("train", "--resume", "{ws}/part"), "in use by process", own_status("part")),
    Case(
        "resume-cfg-gamma",
        ("train", "--resume", "{ws}/part"),
        "gamma must be in (0, 1)",
        edit_json("part/config.json", gamma=2),
    ),
    Case(
        "resume-cfg-lr-inf",
        ("train", "--resume", "{ws}/part"),
        "lr_goal must be",
        edit_json("part/config.json", lr_goal=float("inf")),
    ),
    Case(
        "resume-cfg-lr-string",
        ("train", "--resume", "{ws}/part"),
        "lr_goal must be",
        edit_json("part/config.json", lr_goal="fast"),
    ),
    Case(
        "resume-cfg-threads",
        ("train", "--resume", "{ws}/part"),
        "threads must be",
        edit_json("part/config.json", threads=100000),
    ),
    Case(
        "resume-cfg-bool-int",
        ("train", "--resume", "{ws}/part"),
        "use_eps must be true or false",
        edit_json("part/config.json", use_eps=1),
    ),
    Case(
        "resume-cfg-seed-str",
        ("train", "--resume", "{ws}/part"),
        "seed must be",
        edit_json("part/config.json", seed="zero"),
    ),
    Case(
        "resume-cfg-algo",
        ("train", "--resume", "{ws}/part"),
        "algo must be one of",
        edit_json("part/config.json", algo="dqn"),
    ),
    Case(
        "resume-cfg-task",
        ("train", "--resume", "{ws}/part"),
        "task must be one of",
        edit_json("part/config.json", task="Reach"),
    ),
    Case(
        "resume-cfg-mix", ("train", "--resume", "{ws}/part"), "sum to 1.1", edit_json("part/config.json", mix="0.5-0.6")
    ),
    Case(
        "resume-cfg-unknown",
        ("train", "--resume", "{ws}/part"),
        "unknown config key(s): lr",
        edit_json("part/config.json", lr=1),
    ),
    Case(
        "resume-cfg-no-algo",
        ("train", "--resume", "{ws}/part"),
        "lacks algo",
        edit_json("part/config.json", drop=("algo",)),
    ),
    Case(
        "resume-cfg-qc-nan",
        ("train", "--resume", "{ws}/part"),
        "q_c_limit is nan",
        edit_json("part/config.json", q_c_limit=float("nan")),
    ),
    Case(
        "resume-cfg-list",
        ("train", "--resume", "{ws}/part"),
        "a JSON object is expected",
        write("part/config.json", "[1, 2]"),
    ),
    Case(
        "resume-cfg-not-json",
        ("train", "--resume", "{ws}/part"),
        "config.json: not a valid run config (not readable JSON",
        write("part/config.json", "{gamma"),
    ),
    Case(
        "resume-cfg-binary",
        ("train", "--resume", "{ws}/part"),
        "config.json: not a valid run config (not readable JSON",
        write("part/config.json", b"\xff\xfe\x00"),
    ),
    Case(
        "resume-cfg-sizes",
        ("train", "--resume", "{ws}/part"),
        "does not fit the run's config.json",
        edit_json("part/config.json", hidden=48),
    ),
    Case(
        "resume-cfg-layers",
        ("train", "--resume", "{ws}/part"),
        "does not fit the run's config.json",
        edit_json("part/config.json", layers=3),
    ),
    Case(
        "resume-ckpt-truncated",
        ("train", "--resume", "{ws}/part"),
        "not a readable checkpoint",
        truncate("part/checkpoints/latest.pt"),
    ),
    Case(
        "resume-ckpt-empty",
        ("train", "--resume", "{ws}/part"),
        "not a readable checkpoint",
        write("part/checkpoints/latest.pt", b""),
    ),
    Case(
        "resume-ckpt-no-agent",
        ("train", "--resume", "{ws}/part"),
        "lacks its part 'agent'",
        edit_checkpoint("part/checkpoints/latest.pt", drop=("agent",)),
    ),
    Case(
        "resume-ckpt-no-rng",
        ("train", "--resume", "{ws}/part"),
        "lacks its part 'np_rng'",
        edit_checkpoint("part/checkpoints/latest.pt", drop=("np_rng",)),
    ),
    Case(
        "resume-ckpt-no-opt",
        ("train", "--resume", "{ws}/part"),
        "lacks its part 'optimizers'",
        edit_checkpoint("part/checkpoints/latest.pt", drop=("optimizers",)),
    ),
    Case(
        "resume-ckpt-list",
        ("train", "--resume", "{ws}/part"),
        "not a checkpoint (holds a list",
        edit_checkpoint("part/checkpoints/latest.pt", replace_with=[1, 2]),
    ),
    Case(
        "resume-ckpt-cycle",
        ("train", "--resume", "{ws}/part"),
        "cycle 999 outside 0..6",
        edit_checkpoint("part/checkpoints/latest.pt", cycle=999),
    ),
    Case(
        "resume-ckpt-cycle-str",
        ("train", "--resume", "{ws}/part"),
        "outside 0..6",
        edit_checkpoint("part/checkpoints/latest.pt", cycle="3"),
    ),
    Case(
        "resume-metrics-bad-line",
        ("train", "--resume", "{ws}/part"),
        "metrics.jsonl: line 1 is not JSON",
        write("part/metrics.jsonl", '{"kind": tr\n{"kind": "train", "cycle": 2}\n'),
    ),
    Case(
        "resume-metrics-not-dict",
        ("train", "--resume", "{ws}/part"),
        "line 1 is not a metric line",
        write("part/metrics.jsonl", "[1]\n"),
    ),
    Case(
        "resume-metrics-no-cycle",
        ("train", "--resume", "{ws}/part"),
        "line 1 is not a metric line",
        write("part/metrics.jsonl", '{"kind": "train"}\n'),
    ),
    Case(
        "resume-metrics-binary",
        ("train", "--resume", "{ws}/part"),
        "metrics.jsonl: not readable",
        write("part/metrics.jsonl", b"\xff\xfe\n"),
    ),
    Case(
        "resume-data-json",
        ("train", "--resume", "{ws}/part"),
        "data.json: not readable JSON",
        write("part/data.json", "{"),
    ),
    Case(
        "resume-data-record",
        ("train", "--resume", "{ws}/part"),
        "data.json: not a data record",
        write("part/data.json", '{"data_dir": 3}'),
    ),
    Case(
        "resume-data-changed",
        ("train", "--resume", "{ws}/part"),
        "the training data changed",
        edit_json("part/data.json", sha256="0" * 64),
    ),
    Case(
        "resume-data-gone",
        ("train", "--resume", "{ws}/part"),
        "no such dataset",
        edit_json("part/data.json", data_dir="/nonexistent/rbsl"),
    ),
    # --- eval ---
    Case("eval-file", ("eval", "{ws}/file.txt"), "is a file, not a run directory"),
    Case("eval-missing", ("eval", "{ws}/nowhere"), "no such run directory"),
    Case("eval-empty", ("eval", "{ws}/empty"), "not a run directory"),
    Case("eval-limit-nan", ("eval", "{ws}/run", "--limit", "nan"), "the cost limit l must be in [0, 50]"),
    Case("eval-limit-neg", ("eval", "{ws}/run", "--limit", "-1"), "the cost limit l must be in [0, 50]"),
    Case("eval-limit-inf", ("eval", "{ws}/run", "--limit", "inf"), "the cost limit l must be in [0, 50]"),
    Case("eval-limit-text", ("eval", "{ws}/run", "--limit", "low"), "argument --limit: invalid float value"),
    Case("eval-limit-gcsl", ("eval", "{ws}/run", "--limit", "1"), "this run is gcsl"),
    Case("eval-episodes-0", ("eval", "{ws}/run", "--episodes", "0"), "expected a whole number from 1"),
    Case("eval-episodes-1e12", ("eval", "{ws}/run", "--episodes", "1e12"), "expected a whole number, got '1e12'"),
    Case(
        "eval-episodes-huge",
        ("eval", "{ws}/run", "--episodes", "1000000000000"),
        "expected a whole number from 1 to 100,000",
    ),
    Case(
        "eval-ckpt-truncated",
        ("eval", "{ws}/run"),
        "not a readable checkpoint",
        truncate("run/checkpoints/latest.pt", 0.3),
    ),
    Case("eval-best-missing", ("eval", "{ws}/run"), "has no best checkpoint yet", remove("run/checkpoints/best.pt")),
    Case("eval-no-checkpoint", ("eval", "{ws}/part"), "has no best checkpoint yet", remove("part/checkpoints/best.pt")),
    Case(
        "eval-cfg-sizes",
        ("eval", "{ws}/run"),
        "does not fit the run's config.json",
        edit_json("run/config.json", hidden=40),
    ),
    Case(
        "eval-cfg-task",
        ("eval", "{ws}/run"),
        "does not fit the run's config.json",
        edit_json("run/config.json", task="push"),
    ),
    Case("eval-cfg-gamma", ("eval", "{ws}/run"), "gamma must be in (0, 1)", edit_json("run/config.json", gamma=-0.5)),
    Case(
        "eval-ckpt-no-agent",
        ("eval", "{ws}/run"),
        "lacks its part 'agent'",
        edit_checkpoint("run/checkpoints/latest.pt", drop=("agent",)),
    ),
    Case(
        "eval-ckpt-cycle", ("eval", "{ws}/run"), "outside 0..6", edit_checkpoint("run/checkpoints/latest.pt", cycle=-1)
    ),
    Case(
        "eval-ckpt-tensor-shape",
        ("eval", "{ws}/run"),
        "does not fit",
        edit_checkpoint("run/checkpoints/latest.pt", agent={"x": 1}),
    ),
    # --- curve, table ---
    Case("curve-file", ("curve", "{ws}/file.txt"), "is a file, not a run directory"),
    Case("curve-missing", ("curve", "{ws}/nowhere"), "no such run directory"),
    Case(
        "curve-bad-line",
        ("curve", "{ws}/run"),
        "line 2 is not JSON",
        write("run/metrics.jsonl", '{"kind": "eval", "cycle": 3}\n{oops\n\n'),
    ),
    Case(
        "curve-not-dict", ("curve", "{ws}/run"), "line 1 is not a metric line", write("run/metrics.jsonl", '"eval"\n')
    ),
    Case(
        "curve-cycle-float",
        ("curve", "{ws}/run"),
        "line 1 is not a metric line",
        write("run/metrics.jsonl", '{"kind": "eval", "cycle": 3.5}\n'),
    ),
    Case("curve-bad-config", ("curve", "{ws}/run"), "not a valid run config", edit_json("run/config.json", cycles=0)),
    Case("table-missing", ("table", "{ws}/nowhere"), "no such directory"),
    Case("table-file", ("table", "{ws}/file.txt"), "file.txt: not a directory"),
    Case("table-empty", ("table", "{ws}/empty"), "holds no finished run"),
    Case("table-summary-json", ("table", "{ws}"), "summary.json: not readable JSON", write("run/summary.json", "{")),
    Case("table-summary-list", ("table", "{ws}"), "a JSON object is expected", write("run/summary.json", "[]")),
    Case("table-summary-no-final", ("table", "{ws}"), "no final", edit_json("run/summary.json", drop=("final",))),
    Case(
        "table-summary-task", ("table", "{ws}"), "task 'moon' is not one of", edit_json("run/summary.json", task="moon")
    ),
    Case(
        "table-summary-algo",
        ("table", "{ws}"),
        "algo None is not one of",
        edit_json("run/summary.json", drop=("algo",)),
    ),
    Case(
        "table-summary-seed", ("table", "{ws}"), "seed is not a whole number", edit_json("run/summary.json", seed="0")
    ),
    Case(
        "table-summary-metric",
        ("table", "{ws}"),
        "final lacks a number for eval/success",
        edit_json("run/summary.json", final={"eval/success": "high"}),
    ),
    Case("table-summary-best", ("table", "{ws}"), "no best.metrics", edit_json("run/summary.json", best=3)),
    Case("table-which", ("table", "{ws}", "--which", "worst"), "argument --which: invalid choice"),
    # --- datasets make ---
    Case(
        "make-task",
        ("datasets", "make", "--task", "nope", "--policy", "expert", "--episodes", "2", "--out", "{ws}/m.npz"),
        "unknown task 'nope'",
    ),
    Case(
        "make-policy",
        ("datasets", "make", "--task", "reach", "--policy", "oracle", "--episodes", "2", "--out", "{ws}/m.npz"),
        "invalid choice: 'oracle'",
    ),
    Case(
        "make-episodes-0",
        ("datasets", "make", "--task", "reach", "--policy", "expert", "--episodes", "0", "--out", "{ws}/m.npz"),
        "from 1 to 1,000,000",
    ),
    Case(
        "make-episodes-1e12",
        ("datasets", "make", "--task", "reach", "--policy", "expert", "--episodes", "1e12", "--out", "{ws}/m.npz"),
        "got '1e12'",
    ),
    Case(
        "make-episodes-huge",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "1000000000000",
            "--out",
            "{ws}/m.npz",
        ),
        "from 1 to 1,000,000",
    ),
    Case(
        "make-seed-neg",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--seed",
            "-4",
            "--out",
            "{ws}/m.npz",
        ),
        "from 0 to",
    ),
    Case(
        "make-seed-huge",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--seed",
            "100000000000000000000000000",
            "--out",
            "{ws}/m.npz",
        ),
        "from 0 to 4,294,967,295",
    ),
    Case(
        "make-workers-0",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--workers",
            "0",
            "--out",
            "{ws}/m.npz",
        ),
        "from 1 to 256",
    ),
    Case(
        "make-noise-nan",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--noise",
            "nan",
            "--out",
            "{ws}/m.npz",
        ),
        "noise must lie in [0, 1]",
    ),
    Case(
        "make-noise-2",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--noise",
            "2",
            "--out",
            "{ws}/m.npz",
        ),
        "noise must lie in [0, 1]",
    ),
    Case(
        "make-clearance-order",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--clearance",
            "0.05,0.01",
            "--out",
            "{ws}/m.npz",
        ),
        "clearance must satisfy",
    ),
    Case(
        "make-clearance-text",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--clearance",
            "a,b",
            "--out",
            "{ws}/m.npz",
        ),
        "expected LOW,HIGH",
    ),
    Case(
        "make-clearance-nan",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--clearance",
            "nan,nan",
            "--out",
            "{ws}/m.npz",
        ),
        "clearance must satisfy",
    ),
    Case(
        "make-cost-box",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--cost-box",
            "big",
            "--out",
            "{ws}/m.npz",
        ),
        "invalid choice: 'big'",
    ),
    Case(
        "make-out-suffix",
        ("datasets", "make", "--task", "reach", "--policy", "expert", "--episodes", "2", "--out", "{ws}/m.txt"),
        "must end in .npz",
    ),
    Case(
        "make-out-exists",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--out",
            "{ws}/data/reach_expert.npz",
        ),
        "already exists (use --force",
    ),
    Case(
        "make-out-dir",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--force",
            "--out",
            "{ws}/d.npz",
        ),
        "is a directory",
        mkdir("d.npz"),
    ),
    Case(
        "make-out-under-file",
        (
            "datasets",
            "make",
            "--task",
            "reach",
            "--policy",
            "expert",
            "--episodes",
            "2",
            "--out",
            "{ws}/file.txt/m.npz",
        ),
        "is a file, so",
    ),
    Case(
        "make-out-link",
        ("datasets", "make", "--task", "reach", "--policy", "expert", "--episodes", "2", "--out", "{ws}/l.npz"),
        "a broken symbolic link",
        symlink("l.npz", "nowhere.npz"),
    ),
    # --- datasets mix ---
    Case(
        "mix-swapped",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_random.npz",
            "--random",
            "{ws}/data/reach_expert.npz",
            "--mixture",
            "0.5-0.5",
            "--out",
            "{ws}/x.npz",
        ),
        "are --expert and --random swapped?",
    ),
    Case(
        "mix-same-twice",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/reach_expert.npz",
            "--mixture",
            "0.5-0.5",
            "--out",
            "{ws}/x.npz",
        ),
        "the same data twice?",
    ),
    Case(
        "mix-random-twice",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_random.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.5",
            "--out",
            "{ws}/x.npz",
        ),
        "the same data twice?",
    ),
    Case(
        "mix-of-mixture",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_mix.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.5",
            "--out",
            "{ws}/x.npz",
        ),
        "holds both expert and random episodes",
    ),
    Case(
        "dsmix-sum",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.6",
            "--out",
            "{ws}/x.npz",
        ),
        "sum to 1.1",
    ),
    Case(
        "dsmix-text",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "lots",
            "--out",
            "{ws}/x.npz",
        ),
        "EXPERT-RANDOM",
    ),
    Case(
        "mix-out-is-input",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.5",
            "--force",
            "--out",
            "{ws}/data/reach_expert.npz",
        ),
        "--out names the --expert input",
    ),
    Case(
        "mix-out-exists",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.5",
            "--out",
            "{ws}/data/reach_mix.npz",
        ),
        "already exists",
    ),
    Case(
        "mix-missing",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/nowhere.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.5",
            "--out",
            "{ws}/x.npz",
        ),
        "nowhere.npz: no such file",
    ),
    Case(
        "mix-too-many",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.5",
            "--episodes",
            "400",
            "--out",
            "{ws}/x.npz",
        ),
        "only 8 and 8 are available",
    ),
    Case(
        "mix-episodes-huge",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/reach_random.npz",
            "--mixture",
            "0.5-0.5",
            "--episodes",
            "1000000000000",
            "--out",
            "{ws}/x.npz",
        ),
        "from 1 to 10,000,000",
    ),
    Case(
        "mix-tasks",
        (
            "datasets",
            "mix",
            "--expert",
            "{ws}/data/reach_expert.npz",
            "--random",
            "{ws}/data/push_random.npz",
            "--mixture",
            "0.5-0.5",
            "--out",
            "{ws}/x.npz",
        ),
        "cannot mix tasks 'reach' and 'push'",
    ),
    # --- datasets list, info ---
    Case("list-missing", ("datasets", "list", "{ws}/nowhere"), "no such directory"),
    Case("list-file", ("datasets", "list", "{ws}/file.txt"), "not a directory"),
    Case("info-missing", ("datasets", "info", "{ws}/nowhere.npz"), "no such file"),
    Case("info-dir", ("datasets", "info", "{ws}/empty"), "is a directory, not a dataset file"),
    Case(
        "info-broken-link",
        ("datasets", "info", "{ws}/bl.npz"),
        "a broken symbolic link",
        symlink("bl.npz", "nowhere.npz"),
    ),
    Case(
        "info-no-card",
        ("datasets", "info", "{ws}/bad/nc.npz"),
        "its card nc.json is missing",
        chain(bad_copy("nc"), remove("bad/nc.json")),
    ),
    Case(
        "info-card-json",
        ("datasets", "info", "{ws}/bad/cj.npz"),
        "not a readable JSON card",
        bad_copy("cj", card_text="{"),
    ),
    Case(
        "info-card-list",
        ("datasets", "info", "{ws}/bad/cl.npz"),
        "a card must be a JSON object",
        bad_copy("cl", card_text="[]"),
    ),
    Case(
        "info-card-no-sha",
        ("datasets", "info", "{ws}/bad/cs.npz"),
        "the card lacks 'sha256'",
        chain(bad_copy("cs"), edit_json("bad/cs.json", drop=("sha256",))),
    ),
    Case(
        "info-card-format", ("datasets", "info", "{ws}/bad/cf.npz"), "unknown format", bad_copy("cf", {"format": "v0"})
    ),
    Case(
        "info-card-task",
        ("datasets", "info", "{ws}/bad/ct.npz"),
        "unknown task 'moon'",
        bad_copy("ct", {"task": "moon"}),
    ),
    Case(
        "info-card-episodes",
        ("datasets", "info", "{ws}/bad/ce.npz"),
        "the card's 'episodes' is 'eight', not a whole number",
        bad_copy("ce", {"episodes": "eight"}),
    ),
    Case(
        "info-card-episodes-count",
        ("datasets", "info", "{ws}/bad/cn.npz"),
        "holds 8 episodes, its card says 9",
        bad_copy("cn", {"episodes": 9}),
    ),
    Case(
        "info-card-horizon",
        ("datasets", "info", "{ws}/bad/ch.npz"),
        "the card's horizon is 40",
        bad_copy("ch", {"horizon": 40}),
    ),
    Case(
        "info-card-cost-box",
        ("datasets", "info", "{ws}/bad/cb.npz"),
        "unknown cost box 'huge'",
        bad_copy("cb", {"cost_box": "huge"}),
    ),
    Case(
        "info-checksum",
        ("datasets", "info", "{ws}/bad/sha.npz"),
        "checksum mismatch",
        bad_copy("sha", {"sha256": "0" * 64}),
    ),
    Case(
        "info-truncated",
        ("datasets", "info", "{ws}/bad/tr.npz"),
        "not a readable .npz archive",
        chain(bad_copy("tr"), truncate("bad/tr.npz", 0.6)),
    ),
    Case(
        "info-not-zip",
        ("datasets", "info", "{ws}/bad/nz.npz"),
        "not a readable .npz archive",
        chain(bad_copy("nz"), write("bad/nz.npz", b"hello")),
    ),
    Case(
        "info-empty-file",
        ("datasets", "info", "{ws}/bad/ef.npz"),
        "not a readable .npz archive",
        chain(bad_copy("ef"), write("bad/ef.npz", b"")),
    ),
    Case(
        "info-huge-header",
        ("datasets", "info", "{ws}/bad/huge.npz"),
        "claims 1,000,000,000 episodes",
        fake_npz("bad/huge.npz", {"o": (1_000_000_000, 51, 19)}),
    ),
    Case(
        "info-short-data",
        ("datasets", "info", "{ws}/bad/short.npz"),
        "'o' claims 31,008 bytes of data",
        fake_npz("bad/short.npz", {"o": (8, 51, 19)}),
    ),
    Case(
        "info-header-shape",
        ("datasets", "info", "{ws}/bad/shape.npz"),
        "'o' has shape (8, 51, 20)",
        fake_npz("bad/shape.npz", {"o": (8, 51, 20)}),
    ),
    Case(
        "info-header-dtype",
        ("datasets", "info", "{ws}/bad/dtype.npz"),
        "'o' has dtype float64",
        fake_npz("bad/dtype.npz", {"o": (8, 51, 19)}, {"o": "<f8"}),
    ),
    Case(
        "info-object-array",
        ("datasets", "info", "{ws}/bad/obj.npz"),
        "object array (pickled data is refused)",
        object_npz("bad/obj.npz"),
    ),
    Case(
        "info-mismatched-n",
        ("datasets", "info", "{ws}/bad/n.npz"),
        "'o' has shape (8, 51, 19), expected (7, 51, 19)",
        fake_npz("bad/n.npz", {"u": (7, 50, 4)}),
    ),
    # --- tour ---
    Case(
        "tour-frames-file",
        ("tour", "--tasks", "reach", "--episodes", "1", "--frames", "{ws}/file.txt"),
        "is a file, not a folder",
    ),
    Case(
        "tour-frames-under-file",
        ("tour", "--tasks", "reach", "--episodes", "1", "--frames", "{ws}/file.txt/f"),
        "{ws}/file.txt is a file, so {ws}/file.txt/f cannot be made below it",
    ),
    Case("tour-task", ("tour", "--tasks", "moon"), "unknown task 'moon'"),
    Case("tour-policy", ("tour", "--tasks", "reach", "--policies", "oracle"), "oracle"),
    Case("tour-no-policy", ("tour", "--tasks", "reach", "--policies", ","), "--policies names no policy"),
    Case("tour-episodes-0", ("tour", "--episodes", "0"), "from 1 to 100,000"),
    Case("tour-episodes-1e12", ("tour", "--episodes", "1e12"), "got '1e12'"),
    Case("tour-seed-neg", ("tour", "--seed", "-1"), "from 0 to"),
    # --- sweep ---
    Case(
        "sweep-seeds-text",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--seeds", "a,b", "--out", "{ws}/sw"),
        "--seeds expects comma-separated whole numbers",
    ),
    Case(
        "sweep-seeds-empty",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--seeds", ",", "--out", "{ws}/sw"),
        "--seeds names no seed",
    ),
    Case(
        "sweep-seeds-neg",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--seeds", "-1", "--out", "{ws}/sw"),
        "seed must be >= 0",
    ),
    Case(
        "sweep-algos",
        ("sweep", "--algos", "gcsl,dqn", "--tasks", "reach", "--out", "{ws}/sw"),
        "unknown algorithm 'dqn'",
    ),
    Case(
        "sweep-algos-empty", ("sweep", "--algos", ",", "--tasks", "reach", "--out", "{ws}/sw"), "--algos names nothing"
    ),
    Case(
        "sweep-mixes",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--mixes", "0.5-0.5,1-1", "--out", "{ws}/sw"),
        "sum to 2",
    ),
    Case(
        "sweep-set",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--set", "gamma=2", "--out", "{ws}/sw"),
        "gamma must be in (0, 1)",
    ),
    Case(
        "sweep-out-file",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--out", "{ws}/file.txt"),
        "is a file, not a folder",
    ),
    Case(
        "sweep-workers-0",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--workers", "0", "--out", "{ws}/sw"),
        "from 1 to 256",
    ),
    Case(
        "sweep-backend",
        ("sweep", "--algos", "gcsl", "--tasks", "reach", "--backend", "slurm", "--out", "{ws}/sw"),
        "invalid choice: 'slurm'",
    ),
    Case(
        "sweep-other-config",
        (
            "sweep",
            "--algos",
            "gcsl",
            "--tasks",
            "reach",
            "--mixes",
            "0.5-0.5",
            "--seeds",
            "0",
            "--preset",
            "smoke",
            "--set",
            "cycles=9",
            "--out",
            "{ws}/sw",
        ),
        "holds a run with another config (cycles 6, this sweep: 9)",
        copy("part", "sw/gcsl_reach_0.5-0.5_s0"),
    ),
    Case(
        "sweep-bad-config",
        (
            "sweep",
            "--algos",
            "gcsl",
            "--tasks",
            "reach",
            "--mixes",
            "0.5-0.5",
            "--seeds",
            "0",
            "--preset",
            "smoke",
            "--out",
            "{ws}/sw",
        ),
        "gcsl_reach_0.5-0.5_s0/config.json: not a valid run config (not readable JSON",
        chain(copy("part", "sw/gcsl_reach_0.5-0.5_s0"), write("sw/gcsl_reach_0.5-0.5_s0/config.json", "{")),
    ),
    Case(
        "sweep-dir-is-file",
        (
            "sweep",
            "--algos",
            "gcsl",
            "--tasks",
            "reach",
            "--mixes",
            "0.5-0.5",
            "--seeds",
            "0",
            "--preset",
            "smoke",
            "--out",
            "{ws}/sw",
        ),
        "gcsl_reach_0.5-0.5_s0: is a file, not a run directory",
        write("sw/gcsl_reach_0.5-0.5_s0", "x"),
    ),
    # --- render, plot, tui ---
    Case("render-format", ("render", "{ws}/run", "--out", "{ws}/x.svg"), "unknown output format '.svg'"),
    Case(
        "render-out-under-file",
        ("render", "{ws}/run", "--out", "{ws}/file.txt/x.html"),
        "{ws}/file.txt is a file, so {ws}/file.txt/x.html cannot be made below it",
    ),
    Case(
        "render-out-dir", ("render", "{ws}/run", "--out", "{ws}/e.html", "--force"), "is a directory", mkdir("e.html")
    ),
    Case(
        "render-both",
        ("render", "{ws}/run", "--dataset", "{ws}/data/reach_expert.npz", "--out", "{ws}/x.html"),
        "one of them",
    ),
    Case(
        "render-episodes",
        ("render", "{ws}/run", "--episodes", "-1", "--out", "{ws}/x.html"),
        "expected episode numbers",
    ),
    Case("plot-missing", ("plot", "{ws}/nowhere", "--out", "{ws}/p"), "no such directory"),
    Case("plot-out-file", ("plot", "{ws}", "--out", "{ws}/file.txt"), "is a file, not a folder"),
    Case("tui-root-file", ("tui", "--root", "{ws}/file.txt"), "not a directory"),
    Case("tui-refresh", ("tui", "--root", "{ws}", "--refresh", "nan"), "--refresh must be > 0 seconds"),
]


# --- the newer commands (issue 24): render, tradeoff, datasets export/import/list/info, tour ----------


def edit_npz(rel: str, drop: tuple[str, ...] = (), **changes: Any) -> Setup:
    """Rewrite the ``.npz`` ``rel`` with some arrays replaced (a callable gets the old array) or dropped."""

    def run(ws: Path) -> None:
        path = ws / rel
        with np.load(path, allow_pickle=False) as archive:
            arrays = {k: archive[k] for k in archive.files if k not in drop}
        for key, value in changes.items():
            arrays[key] = value(arrays[key]) if callable(value) else value
        with path.open("wb") as f:
            np.savez(f, **arrays)

    return run


def pickled_npz(rel: str) -> Setup:
    """The ``.npz`` ``rel`` with its ``seed`` array stored as a pickled object array."""

    def run(ws: Path) -> None:
        path = ws / rel
        with np.load(path, allow_pickle=False) as archive:
            arrays: dict[str, Any] = {k: archive[k] for k in archive.files}
        arrays["seed"] = np.array([{"x": 1}] * len(arrays["seed"]), dtype=object)
        with path.open("wb") as f:
            np.savez(f, **arrays)

    return run


def fake_rbsl(rel: str) -> Setup:
    """A copy of the finished gcsl run ``run`` relabelled as an RbSL run (enough for the checks before work)."""
    return chain(
        copy("run", rel),
        edit_json(f"{rel}/config.json", algo="rbsl"),
        edit_json(f"{rel}/summary.json", algo="rbsl"),
    )


def exported(root: str = "mroot") -> Setup:
    """``data/reach_expert.npz`` exported as the Minari dataset ``rbsl_lab/FetchReachObstacle/reach_expert-v0``."""

    def run(ws: Path) -> None:
        from rbsl_lab.data.minari_io import export_minari

        export_minari(ws / "data" / "reach_expert.npz", ws / root)

    return run


MINARI_ID = "rbsl_lab/FetchReachObstacle/reach_expert-v0"
MINARI_META = f"mroot/{MINARI_ID}/data/metadata.json"


def edit_minari_card(drop: tuple[str, ...] = (), **changes: Any) -> Setup:
    def run(ws: Path) -> None:
        path = ws / MINARI_META
        meta = json.loads(path.read_text())
        for key in drop:
            meta["rbsl_lab_card"].pop(key)
        meta["rbsl_lab_card"].update(changes)
        path.write_text(json.dumps(meta))

    return run


def listing_folder(*names: str) -> Setup:
    """``lst/`` holding a good dataset and the bad files named (each with a card beside it)."""

    def run(ws: Path) -> None:
        folder = ws / "lst"
        folder.mkdir()
        src = ws / "data" / "reach_expert.npz"
        shutil.copy2(src, folder / "good.npz")
        shutil.copy2(src.with_suffix(".json"), folder / "good.json")
        for name in names:
            shutil.copy2(src.with_suffix(".json"), folder / f"{name}.json")
            dst = folder / f"{name}.npz"
            if name == "empty":
                dst.write_bytes(b"")
            elif name == "cut":
                dst.write_bytes(src.read_bytes()[: src.stat().st_size // 2])
            elif name == "passwd":
                dst.symlink_to("/etc/passwd")
            elif name == "pickled":
                object_npz(f"lst/{name}.npz")(ws)
            elif name == "high":
                shutil.copy2(src, dst)
                edit_json(f"lst/{name}.json", success_rate="high")(ws)
            else:
                raise ValueError(name)

    return run


def cut_tail(rel: str, nbytes: int) -> Setup:
    """``rel`` without its last ``nbytes`` bytes (a last line cut short)."""

    def run(ws: Path) -> None:
        path = ws / rel
        path.write_bytes(path.read_bytes()[:-nbytes])

    return run


_EXPORT = ("datasets", "export", "{ws}/data/reach_expert.npz", "--format", "minari", "--out", "{ws}/mx")
_IMPORT = ("datasets", "import", "{ws}/mroot", "--format", "minari", "--id", MINARI_ID, "--out", "{ws}/back.npz")
_FINAL = "run/evals/final.npz"

CASES += [
    # render: a damaged evaluation archive, a file for the run, MUJOCO_GL
    Case("render-eval-half", ("render", "{ws}/run", "--out", "{ws}/x.html"), "not a readable evaluation archive",
         truncate(_FINAL, 0.5)),
    Case("render-eval-tail", ("render", "{ws}/run", "--out", "{ws}/x.html"), "not a readable evaluation archive",
         truncate(_FINAL, 0.995)),
    Case("render-eval-empty", ("render", "{ws}/run", "--out", "{ws}/x.html"), "an empty file", write(_FINAL, b"")),
    Case("render-eval-text", ("render", "{ws}/run", "--out", "{ws}/x.html"), "not a readable evaluation archive",
         write(_FINAL, "qpos,ag\n1,2\n")),
    Case("render-eval-pickled", ("render", "{ws}/run", "--out", "{ws}/x.html"), "pickled data is refused",
         pickled_npz(_FINAL)),
    Case("render-eval-missing-key", ("render", "{ws}/run", "--out", "{ws}/x.html"), "missing key(s) goal",
         edit_npz(_FINAL, drop=("goal",))),
    Case("render-eval-shapes", ("render", "{ws}/run", "--out", "{ws}/x.html"), "'cost' has shape (4, 49), expected",
         edit_npz(_FINAL, cost=lambda a: a[:, :-1])),
    Case("render-eval-episodes", ("render", "{ws}/run", "--out", "{ws}/x.html"), "'goal' has shape (1, 3), expected",
         edit_npz(_FINAL, goal=lambda a: a[:1])),
    Case("render-eval-qpos-2d", ("render", "{ws}/run", "--out", "{ws}/x.html"), "qpos has shape",
         edit_npz(_FINAL, qpos=lambda a: a[:, :, 0])),
    Case("render-eval-nan", ("render", "{ws}/run", "--out", "{ws}/x.html"), "'qpos' holds",
         edit_npz(_FINAL, qpos=lambda a: np.full_like(a, np.nan))),
    Case("render-eval-inf-goal", ("render", "{ws}/run", "--out", "{ws}/x.html"), "'goal' holds 1 NaN or infinite",
         edit_npz(_FINAL, goal=lambda a: np.where(np.arange(a.size).reshape(a.shape) == 0, np.inf, a))),
    Case("render-run-file", ("render", "{ws}/file.txt", "--out", "{ws}/x.html"), "is a file, not a run directory"),
    Case("render-run-missing", ("render", "{ws}/nowhere", "--out", "{ws}/x.html"), "no such run directory"),
    Case("render-best-summary", ("render", "{ws}/run", "--which", "best", "--out", "{ws}/x.html"),
         "names no best cycle", write("run/summary.json", "{")),
    Case("render-mujoco-gl", ("render", "{ws}/run", "--out", "{ws}/x.html"), "MUJOCO_GL='nonsense' is not",
         env=(("MUJOCO_GL", "nonsense"),)),
    # tradeoff: every input checked before any evaluation or write
    Case("tradeoff-summary-json", ("tradeoff", "{ws}/study", "--episodes", "2"), "g/summary.json: not readable JSON",
         chain(fake_rbsl("study/r"), copy("run", "study/g"), write("study/g/summary.json", "{"))),
    Case("tradeoff-config-json", ("tradeoff", "{ws}/study", "--episodes", "2"), "not a valid run config",
         chain(fake_rbsl("study/r"), copy("run", "study/g"), write("study/g/config.json", "{"))),
    Case("tradeoff-limits-empty", ("tradeoff", "{ws}/study", "--limits", ","), "--limits names no limit",
         fake_rbsl("study/r")),
    Case("tradeoff-limits-text", ("tradeoff", "{ws}/study", "--limits", "1,low"), "--limits expects comma-separated",
         fake_rbsl("study/r")),
    Case("tradeoff-limits-nan", ("tradeoff", "{ws}/study", "--limits", "nan"), "the cost limit l must be in [0, 50]",
         fake_rbsl("study/r")),
    Case("tradeoff-file", ("tradeoff", "{ws}/file.txt"), "is a file, not a folder of runs"),
    Case("tradeoff-missing", ("tradeoff", "{ws}/nowhere"), "no such directory"),
    Case("tradeoff-empty", ("tradeoff", "{ws}/empty"), "holds no finished run"),
    Case("tradeoff-out-file", ("tradeoff", "{ws}/study", "--out", "{ws}/file.txt"), "is a file, not a folder",
         fake_rbsl("study/r")),
    Case("tradeoff-no-checkpoint", ("tradeoff", "{ws}/study"), "has no final checkpoint",
         chain(fake_rbsl("study/r"), remove("study/r/checkpoints/latest.pt"))),
    Case("tradeoff-stored-json", ("tradeoff", "{ws}/study"), "limit1.json: not readable JSON",
         chain(fake_rbsl("study/r"), write("study/r/tradeoff/limit1.json", "{"))),
    Case("tradeoff-stored-shape", ("tradeoff", "{ws}/study"), "not a trade-off result",
         chain(fake_rbsl("study/r"), write("study/r/tradeoff/pi_g.json", "[]"))),
    # datasets export: ids, --out, an existing dataset, too little room
    Case("export-id-escape", (*_EXPORT, "--id", "../../escape-v0"), "not a Minari dataset id"),
    Case("export-id-absolute", (*_EXPORT, "--id", "{ws}/abs/x-v0"), "not a Minari dataset id"),
    Case("export-id-spaces", (*_EXPORT, "--id", "not an id"), "not a Minari dataset id"),
    Case("export-id-no-version", (*_EXPORT, "--id", "foo/bar"), "not a Minari dataset id"),
    Case("export-id-no-namespace", (*_EXPORT, "--id", "bar-v0"), "not a Minari dataset id"),
    Case("export-id-dots", (*_EXPORT, "--id", "ns/../x-v0"), "not a Minari dataset id"),
    Case("export-id-link-out", (*_EXPORT, "--id", "ns/x-v0"), "leads out of --out",
         chain(mkdir("mx"), symlink("mx/ns", "empty"))),
    Case("export-out-file", ("datasets", "export", "{ws}/data/reach_expert.npz", "--format", "minari", "--out",
                             "{ws}/file.txt"), "is a file, not a folder"),
    Case("export-out-under-file", ("datasets", "export", "{ws}/data/reach_expert.npz", "--format", "minari",
                                   "--out", "{ws}/file.txt/m"), "file.txt is a file, so"),
    Case("export-bad-dataset", ("datasets", "export", "{ws}/file.txt", "--format", "minari", "--out", "{ws}/mx"),
         "file.txt"),
    Case("export-exists", ("datasets", "export", "{ws}/data/reach_expert.npz", "--format", "minari", "--out",
                           "{ws}/mroot"), "exists already", exported()),
    # datasets import: a damaged metadata.json or card
    Case("import-metadata-json", _IMPORT, "metadata.json: not readable JSON",
         chain(exported(), write(MINARI_META, '{"total_episodes": 8,'))),
    Case("import-card-no-task", _IMPORT, "the card lacks 'task'", chain(exported(), edit_minari_card(drop=("task",)))),
    Case("import-card-task", _IMPORT, "unknown task 'moon'", chain(exported(), edit_minari_card(task="moon"))),
    Case("import-card-sha", _IMPORT, "checksum mismatch", chain(exported(), edit_minari_card(sha256="0" * 64))),
    Case("import-id-escape", ("datasets", "import", "{ws}/mroot", "--format", "minari", "--id", "../x-v0", "--out",
                              "{ws}/back.npz"), "not a Minari dataset id"),
    Case("import-missing", _IMPORT, "no Minari dataset"),
    # datasets list: every file loaded; a missing RBSL_LAB_DATASETS
    Case("list-empty-file", ("datasets", "list", "{ws}/lst"), "1 of 2 .npz file(s) fail to load: empty.npz",
         listing_folder("empty")),
    Case("list-cut-file", ("datasets", "list", "{ws}/lst"), "fail to load: cut.npz", listing_folder("cut")),
    Case("list-pickled-file", ("datasets", "list", "{ws}/lst"), "fail to load: pickled.npz",
         listing_folder("pickled")),
    Case("list-link-passwd", ("datasets", "list", "{ws}/lst"), "fail to load: passwd.npz", listing_folder("passwd")),
    Case("list-card-high", ("datasets", "list", "{ws}/lst"), "fail to load: high.npz", listing_folder("high")),
    Case("list-all-bad", ("datasets", "list", "{ws}/lst"), "4 of 5 .npz file(s) fail to load",
         listing_folder("empty", "cut", "passwd", "pickled")),
    Case("list-env-missing", ("datasets", "list"), "(the shipped datasets, from RBSL_LAB_DATASETS): no such",
         env=(("RBSL_LAB_DATASETS", "{ws}/missing"),)),
    Case("list-env-file", ("datasets", "list"), "not a directory", env=(("RBSL_LAB_DATASETS", "{ws}/file.txt"),)),
    # datasets info / make: what the card says against the arrays; an ignored option
    Case("info-card-policy", ("datasets", "info", "{ws}/bad/pol.npz"), "the card says policy 'random', but 8 of",
         bad_copy("pol", {"policy": "random"})),
    Case("info-card-counts", ("datasets", "info", "{ws}/bad/cnt.npz"), "the card says random_episodes 3",
         bad_copy("cnt", {"random_episodes": 3})),
    Case("info-card-success-high", ("datasets", "info", "{ws}/bad/hi.npz"), "the card's success_rate is 'high'",
         bad_copy("hi", {"success_rate": "high"})),
    Case("make-random-noise", ("datasets", "make", "--task", "reach", "--policy", "random", "--episodes", "2",
                               "--noise", "0.9", "--out", "{ws}/n.npz"), "--policy random takes none"),
    # curve: a finished run whose final evaluation line was cut
    Case("curve-final-cut", ("curve", "{ws}/run"), "its final evaluation line is missing or cut",
         cut_tail("run/metrics.jsonl", 40)),
    # tour
    Case("tour-tasks-empty", ("tour", "--tasks", ","), "--tasks names no task"),
    Case("tour-mujoco-gl", ("tour", "--tasks", "reach", "--episodes", "1"), "MUJOCO_GL='nonsense' is not",
         env=(("MUJOCO_GL", "nonsense"),)),
]  # fmt: skip
