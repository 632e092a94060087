"""An ablation of RbSL: each of its parts switched off alone, one config field away from the default.

The paper has no ablation. Each entry of :data:`ABLATIONS` is a set of ``--set`` overrides of
the paper variant; ``minus switching`` needs no training (the default runs' final checkpoints
evaluated with pi_g alone, :func:`rbsl_lab.tradeoff.evaluate_limits`). A study keeps each
entry's runs in a folder named after it (``<study>/<name>/rbsl_<task>_<mix>_s<seed>``);
:func:`ablation_rows` reads them back, and :func:`to_markdown` gives the table with each
row's change from the default.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rbsl_lab.algos.config import resolve_config
from rbsl_lab.errors import InvalidOptionError
from rbsl_lab.sweep import SweepItem
from rbsl_lab.tradeoff import seed_stats

#: Folder name -> (what is removed, the overrides). ``default`` is the paper variant as it is.
ABLATIONS: dict[str, tuple[str, dict[str, Any]]] = {
    "default": ("RbSL (paper variant, every part on)", {}),
    "minus_filtering": ("minus D_rec filtering (every episode in D_rec)", {"filtering": "none"}),
    "minus_shaping": ("minus cost shaping (eq. 12)", {"shaping": "release"}),
    "minus_neg_penalty": ("minus the negative-action penalty", {"neg_penalty": "none"}),
    "minus_td3bc": ("minus the TD3+BC term (alpha 0, eq. 8)", {"alpha": 0.0}),
    "minus_eps": ("minus eps(A) (eq. 7)", {"use_eps": False}),
    "minus_unsafe_end": ("minus the unsafe-ending rule (eq. 6)", {"unsafe_end_rule": False}),
    "polyak_0.9": ("Polyak 0.9 (AWGCSL's) instead of 0.95", {"polyak": 0.9}),
}


def plan_ablation(
    study: Path,
    task: str,
    mix: str,
    seeds: list[int],
    preset: str = "tiny",
    overrides: dict[str, Any] | None = None,
    names: list[str] | None = None,
) -> list[SweepItem]:
    """The runs of an ablation study: every entry of :data:`ABLATIONS` (or ``names``) x ``seeds``.

    ``overrides`` apply to every entry (e.g. the budget's sizes); an entry's own switch wins.
    Runs are ordered seed-major, so a pool of two finishes the default and the first entries
    of every seed first.
    """
    unknown = sorted(set(names or []) - set(ABLATIONS))
    if unknown:
        raise InvalidOptionError(f"unknown ablation entr(ies) {', '.join(unknown)}; valid: {', '.join(ABLATIONS)}")
    items = []
    for seed in seeds:
        for name in names or list(ABLATIONS):
            cfg = resolve_config(
                "rbsl", task, mix, seed, preset, "paper", **{**(overrides or {}), **ABLATIONS[name][1]}
            )
            items.append(SweepItem(cfg, study / name / f"rbsl_{cfg.task}_{mix}_s{seed}"))
    return items


#: Folder of a study's WGCSL runs at the same budget (``rbsl-lab sweep --algos wgcsl``), if any:
#: RbSL's pi_g is WGCSL plus three changes, so the pi_g column reads against it.
REFERENCE = "wgcsl_reference"


@dataclass(frozen=True)
class AblationRow:
    """One row of the ablation table (mean and population std over seeds).

    Attributes:
        name: Folder name (``minus_switching`` for pi_g alone).
        label: What is removed.
        seeds: Runs averaged.
        success: Mean final success rate.
        success_std: Its std.
        cost: Mean final cost return.
        cost_std: Its std.
        recovery_frac: Mean share of steps pi_r acted.
        pi_g_success: Mean success of the same checkpoints with pi_g alone (``nan`` if not
            evaluated).
        pi_g_cost: Their mean cost return.
    """

    name: str
    label: str
    seeds: int
    success: float
    success_std: float
    cost: float
    cost_std: float
    recovery_frac: float
    pi_g_success: float = float("nan")
    pi_g_cost: float = float("nan")


def _row(name: str, label: str, metrics: list[dict[str, float]], pi_g: list[dict[str, float]]) -> AblationRow:
    gs = float(np.mean([m["eval/success"] for m in pi_g])) if pi_g else float("nan")
    gc = float(np.mean([m["eval/cost_return"] for m in pi_g])) if pi_g else float("nan")
    return AblationRow(name, label, len(metrics), *seed_stats(metrics), gs, gc)


def ablation_rows(study: Path) -> list[AblationRow]:
    """The rows of a study, in :data:`ABLATIONS` order, ``minus_switching`` after ``default``.

    Each row averages the final evaluations (``summary.json``) of the runs in its folder, and
    their pi_g-alone re-evaluations (``tradeoff/pi_g.json``) where present;
    ``minus_switching`` is the default runs' pi_g alone as a row of its own, and WGCSL's runs
    in :data:`REFERENCE` close the table. Entries without finished runs are left out.
    """
    rows = []
    for name, (label, _) in ABLATIONS.items():
        runs = sorted((study / name).glob("*/summary.json"))
        pi_g = [json.loads(p.read_text())["metrics"] for p in sorted((study / name).glob("*/tradeoff/pi_g.json"))]
        if runs:
            rows.append(_row(name, label, [json.loads(p.read_text())["final"] for p in runs], pi_g))
        if name == "default" and pi_g:
            label = "minus switching (pi_g alone, the default runs' final checkpoints)"
            rows.append(_row("minus_switching", label, pi_g, []))
    reference = sorted((study / REFERENCE).glob("*/summary.json"))
    if reference:
        label = "WGCSL at the same budget (reference: pi_g without its TD3+BC term, unsafe-ending rule, Polyak 0.95)"
        rows.append(_row(REFERENCE, label, [json.loads(p.read_text())["final"] for p in reference], []))
    return rows


def to_markdown(rows: list[AblationRow]) -> str:
    """The rows as a Markdown table with each row's change in success and cost from ``default``."""
    base = next((r for r in rows if r.name == "default"), None)
    out = [
        "| variant | seeds | success | cost return | pi_r share | change in success | change in cost "
        "| its pi_g alone: success / cost |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ds = f"{r.success - base.success:+.3f}" if base and r is not base else ""
        dc = f"{r.cost - base.cost:+.2f}" if base and r is not base else ""
        pi_g = f"{r.pi_g_success:.3f} / {r.pi_g_cost:.2f}" if np.isfinite(r.pi_g_success) else ""
        out.append(
            f"| {r.label} | {r.seeds} | {r.success:.3f} ± {r.success_std:.3f} | {r.cost:.2f} ± {r.cost_std:.2f} | "
            f"{r.recovery_frac:.3f} | {ds} | {dc} | {pi_g} |"
        )
    return "\n".join(out) + "\n"
