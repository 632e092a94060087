"""Run directories: layout, atomic writes, checkpoints and the metric vocabulary.

A run directory holds::

    config.json            the resolved TrainConfig
    metrics.jsonl          one JSON object per line (vocabulary below)
    checkpoints/latest.pt  everything needed to resume (weights, optimisers, RNG and queue states)
    checkpoints/best.pt    the weights at the best periodic evaluation
    evals/cycle_NNNNNN.npz the episodes of each periodic evaluation
    evals/final.npz        the episodes of the final evaluation
    summary.json           final and best evaluation (labelled), written when the run ends
    status.json            the owner's pid, start time and heartbeat, and how the run ended (rbsl_lab.run_state)
    .status.lock           empty: its flock serialises claims of status.json
    events.out.tfevents.*  with ``tensorboard``: the metric lines as TensorBoard scalars

Checkpoints are ``torch.save`` dicts of tensors and plain values, loaded with
``weights_only=True``; every file is written to a temporary name and renamed into place.

Metric vocabulary (``metrics.jsonl``; every line has ``kind`` and ``cycle``, and ``updates``,
the gradient updates so far):

======================== ================================================================
``kind: train``          averages over the cycles since the last line
``loss/actor``           goal policy loss (eq. 8; GCSL: squared error; GoFAR: weighted regression; AM: -Q + lambda Q_C)
``loss/bc``              its weighted regression part
``loss/critic``          goal critic TD loss
``q/goal``               mean Q_g on the batch
``weights/mean``         mean WGCSL weight (eq. 7)
``weights/full_share``   share of samples with A > A_hat (weight factor 1, not eps)
``adv/mean``             mean advantage
``adv/threshold``        the percentile threshold A_hat
``loss/q_r``             recovery critic loss, penalty included
``loss/neg_penalty``     the negative-action penalty
``loss/q_c``             cost critic loss (eq. 9)
``loss/actor_r``         recovery policy loss (eq. 10)
``q/recovery``           mean Q_r on the batch
``q/cost``               mean Q_C on the batch
``q/cost_pi_r``          mean Q_C(s, pi_r(s, g), g)
``loss/value``           GoFAR value loss ((1 - gamma) V(s_0) + chi^2 term)
``reward/disc_mean``     GoFAR mean discriminator reward
``loss/disc``            GoFAR discriminator cross-entropy
``loss/disc_gp``         GoFAR discriminator gradient penalty
``loss/conservative``    AM-lag conservative term (Q of softmax-sampled uniform actions)
``q/cost_pi``            AM-lag mean Q_C(s, pi(s, g), g)
``lagrange/multiplier``  AM-lag Lagrange multiplier used by the updates (mean over the window)
``lagrange/multiplier_next`` AM-lag multiplier after the window's last update
``kind: eval``           one periodic evaluation
``eval/success``         success rate
``eval/discounted_return`` mean sum_t gamma^t r_t
``eval/cost_return``     mean violating steps per episode (Table I's cost return)
``eval/violation_share`` share of episodes with a violation
``eval/cost_return_paper`` the cost return on the paper's box (section V-A), from the stored positions
``eval/cost_return_release`` the same episodes on the release's box (the box of the paper's Table I)
``eval/violation_share_paper`` share of episodes with a violation on the paper's box
``eval/violation_share_release`` the same on the release's box
``eval/goal_progress``   mean share of the start-to-goal distance covered (1 = on the goal)
``eval/recovery_frac``   share of steps where pi_r acted (RbSL; ``switch/recovery_frac``)
``eval/q_c_mean``        mean Q_C(s, pi_g(s, g), g) along the episodes
``eval/episodes``        episodes evaluated
``kind: final``          the final evaluation (same keys as ``eval``)
======================== ================================================================
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch

from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.errors import RbslError
from rbsl_lab.paths import atomic_write_bytes

METRIC_KEYS: tuple[str, ...] = (
    "loss/actor",
    "loss/bc",
    "loss/critic",
    "q/goal",
    "weights/mean",
    "weights/full_share",
    "adv/mean",
    "adv/threshold",
    "loss/q_r",
    "loss/neg_penalty",
    "loss/q_c",
    "loss/actor_r",
    "q/recovery",
    "q/cost",
    "q/cost_pi_r",
    "loss/value",
    "reward/disc_mean",
    "loss/disc",
    "loss/disc_gp",
    "loss/conservative",
    "q/cost_pi",
    "lagrange/multiplier",
    "lagrange/multiplier_next",
    "eval/success",
    "eval/discounted_return",
    "eval/cost_return",
    "eval/violation_share",
    "eval/cost_return_paper",
    "eval/cost_return_release",
    "eval/violation_share_paper",
    "eval/violation_share_release",
    "eval/goal_progress",
    "eval/recovery_frac",
    "eval/q_c_mean",
    "eval/episodes",
)


class RunDirError(RbslError, ValueError):
    """A directory that is not a run directory, or one that cannot be used as asked."""


class RunCompleteError(RunDirError):
    """``--resume`` of a run that has finished (its ``summary.json`` exists)."""


def atomic_write_json(path: Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON, atomically."""
    atomic_write_bytes(path, (json.dumps(obj, indent=2) + "\n").encode())


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """``torch.save`` to a temporary file, then rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        torch.save(state, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def load_checkpoint(path: Path) -> dict[str, Any]:
    """Load a checkpoint without unpickling arbitrary objects (``weights_only=True``)."""
    try:
        state: dict[str, Any] = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise RunDirError(f"{path}: no such checkpoint") from None
    except Exception as exc:  # a truncated or foreign file
        raise RunDirError(f"{path}: not a readable checkpoint ({type(exc).__name__})") from None
    if not isinstance(state, dict):
        raise RunDirError(f"{path}: not a checkpoint (holds a {type(state).__name__}, not a dict)")
    return state


def read_config(run_dir: Path) -> TrainConfig:
    """The config of a run directory (raises :class:`RunDirError` if it is not one)."""
    path = run_dir / "config.json"
    if run_dir.exists() and not run_dir.is_dir():
        raise RunDirError(f"{run_dir}: is a file, not a run directory")
    if not run_dir.is_dir():
        raise RunDirError(f"{run_dir}: no such run directory")
    if not path.exists():
        raise RunDirError(f"{run_dir}: not a run directory (no config.json)")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{path}: not a valid run config (not readable JSON: {type(exc).__name__})") from None
    if not isinstance(data, dict):
        raise RunDirError(f"{path}: not a valid run config (a JSON object is expected)")
    try:
        return TrainConfig.from_dict(data)
    except (ValueError, TypeError) as exc:
        raise RunDirError(f"{path}: not a valid run config ({exc})") from None


def read_metrics(run_dir: Path) -> list[dict[str, Any]]:
    """All lines of ``metrics.jsonl`` (an empty list if there are none yet).

    A last line without its newline that does not parse is a write in progress (or cut short by
    a kill) and is left out; any other line must be a JSON object with a ``kind`` and an
    integer ``cycle``.

    Raises:
        RunDirError: naming the file and line of the first line that is not a metric line.
    """
    path = run_dir / "metrics.jsonl"
    if not path.exists():
        return []
    try:
        text = path.read_bytes().decode()
    except (OSError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path}: not readable ({type(exc).__name__})") from None
    lines = text.split("\n")
    out: list[dict[str, Any]] = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if number == len(lines):  # the last line, without its newline: a torn write
                break
            raise RunDirError(f"{path}: line {number} is not JSON (a damaged metrics log)") from None
        if (
            not isinstance(record, dict)
            or not isinstance(record.get("kind"), str)
            or not isinstance(record.get("cycle"), int)
            or isinstance(record.get("cycle"), bool)
        ):
            raise RunDirError(f"{path}: line {number} is not a metric line (needs kind and an integer cycle)")
        out.append(record)
    return out


def truncate_metrics(run_dir: Path, cycle: int) -> None:
    """Drop metric lines written after ``cycle`` (a resumed run rewrites them identically)."""
    kept = [m for m in read_metrics(run_dir) if m["cycle"] <= cycle and m["kind"] != "final"]
    atomic_write_bytes(run_dir / "metrics.jsonl", "".join(json.dumps(m) + "\n" for m in kept).encode())


def append_metrics(run_dir: Path, record: dict[str, Any]) -> None:
    """Append one line to ``metrics.jsonl`` (flushed and fsynced, so a kill loses nothing before it)."""
    with (run_dir / "metrics.jsonl").open("a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())
