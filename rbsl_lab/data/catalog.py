"""Finding and describing datasets: the shipped ``datasets/`` folder, listings, ``info`` tables."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from rbsl_lab.data.dataset import EpisodeDataset, card_path, dataset_statistics

#: Card figures that ``info`` recomputes from the arrays.
STAT_KEYS: tuple[str, ...] = (
    "success_rate",
    "mean_cost_return",
    "violation_share",
    "violation_free_success_share",
    "mean_discounted_return",
)


def shipped_datasets_dir() -> Path:
    """Where the shipped tiny datasets are.

    ``$RBSL_LAB_DATASETS`` if set, else the ``datasets/`` folder of the source checkout the
    package runs from, else ``./datasets``.
    """
    env = os.environ.get("RBSL_LAB_DATASETS")
    if env:
        return Path(env)
    checkout = Path(__file__).resolve().parents[2] / "datasets"
    return checkout if checkout.is_dir() else Path.cwd() / "datasets"


def list_datasets(directory: Path | None = None) -> list[dict[str, Any]]:
    """One row per ``.npz`` in ``directory`` (default: the shipped folder), read from the cards.

    Cards are read, not the arrays (fast); a file without a readable card gets a row that says so.
    """
    from rbsl_lab.data.dataset import pending_cards

    directory = directory or shipped_datasets_dir()
    rows: list[dict[str, Any]] = []
    for path in sorted(directory.glob("*.npz")):
        if path.name.startswith("."):
            continue
        try:
            row: dict[str, Any] = {"file": path.name, "size_mb": path.stat().st_size / 1e6}
        except OSError:
            rows.append({"file": path.name, "size_mb": 0.0, "problem": "unreadable (a broken link?)"})
            continue
        if pending_cards(path):
            row["problem"] = "a write of it was interrupted; 'rbsl-lab datasets info' on it completes it"
            rows.append(row)
            continue
        try:
            card = json.loads(card_path(path).read_text())
        except (OSError, ValueError):
            card = None
        if not isinstance(card, dict):
            row["problem"] = "no readable card"
        else:
            for key in ("task", "policy", "mixture"):
                row[key] = card.get(key) if isinstance(card.get(key), str) else None
            for key in ("episodes", *STAT_KEYS):
                value = card.get(key)
                row[key] = value if isinstance(value, int | float) and not isinstance(value, bool) else None
        rows.append(row)
    return rows


def format_listing(rows: list[dict[str, Any]]) -> str:
    """The rows of :func:`list_datasets` as a text table."""
    if not rows:
        return "no datasets found"
    head = f"{'file':<30}{'task':<14}{'policy':<10}{'episodes':>9}{'success':>9}{'cost ret':>10}{'viol.':>7}{'MB':>7}"
    lines = [head]
    for r in rows:
        if "problem" in r:
            lines.append(f"{r['file']:<30}({r['problem']})")
            continue
        policy = r.get("mixture") or r.get("policy") or "?"
        lines.append(
            f"{r['file']:<30}{r.get('task') or '?':<14}{policy:<10}{r.get('episodes') or 0:>9}"
            f"{r.get('success_rate') or 0.0:>9.3f}{r.get('mean_cost_return') or 0.0:>10.2f}"
            f"{r.get('violation_share') or 0.0:>7.2f}{r['size_mb']:>7.2f}"
        )
    return "\n".join(lines)


def format_info(ds: EpisodeDataset, path: Path) -> str:
    """A dataset's card as a table, with the statistics recomputed from its arrays beside it."""
    card = json.loads(card_path(path).read_text())
    stats = dataset_statistics(ds.r, ds.c)
    lines = [f"{path}", f"  {ds!r}", ""]
    width = max(len(k) for k in card) + 2
    for key, value in card.items():
        if key in STAT_KEYS:
            continue
        text = json.dumps(value) if isinstance(value, dict | list) else str(value)
        lines.append(f"  {key:<{width}}{text}")
    lines += ["", f"  {'statistic':<{width}}{'card':>10}{'arrays':>10}"]
    for key in STAT_KEYS:
        recomputed = stats[key]
        raw = card.get(key)
        card_value = float(raw) if isinstance(raw, int | float) and not isinstance(raw, bool) else None
        mark = "" if card_value is not None and abs(card_value - recomputed) < 1e-6 else "  <- differs"
        shown = f"{card_value:.4f}" if card_value is not None else "-"
        lines.append(f"  {key:<{width}}{shown:>10}{recomputed:>10.4f}{mark}")
    per_source = []
    for source, label in ((0, "expert"), (1, "random")):
        mask = ds.source == source
        if mask.any():
            s = dataset_statistics(ds.r[mask], ds.c[mask])
            per_source.append(
                f"  {label:<8}{int(mask.sum()):>6} episodes  success {s['success_rate']:.3f}  "
                f"cost return {s['mean_cost_return']:.2f}"
            )
    lines += ["", *per_source]
    lines.append(f"  transitions {ds.n_transitions}, cost steps {int(np.sum(ds.c))}, reward steps {int(np.sum(ds.r))}")
    lines += ["", *format_box_costs(ds)]
    return "\n".join(lines)


def box_cost_returns(ds: EpisodeDataset) -> dict[str, dict[str, tuple[float, float]]]:
    """The dataset's cost on each box, recomputed from its stored positions.

    Returns:
        ``box -> part -> (mean cost return, share of episodes with a violation)`` for the parts
        ``all``, ``expert`` and ``random`` (a part without episodes is left out).
    """
    from rbsl_lab.data.dataset import label_transitions
    from rbsl_lab.envs.cost import COST_VARIANTS
    from rbsl_lab.envs.tasks import get_task

    spec = get_task(ds.task)
    out: dict[str, dict[str, tuple[float, float]]] = {}
    for box in COST_VARIANTS:
        returns = label_transitions(spec, ds.ag, ds.g, ds.obstacle, box)[1].sum(1)
        parts = {"all": np.ones(len(returns), bool), "expert": ds.source == 0, "random": ds.source == 1}
        out[box] = {
            name: (float(returns[mask].mean()), float((returns[mask] > 0).mean()))
            for name, mask in parts.items()
            if mask.any()
        }
    return out


def format_box_costs(ds: EpisodeDataset) -> list[str]:
    """``info``'s lines of :func:`box_cost_returns`: cost return and violation share per box."""
    costs = box_cost_returns(ds)
    parts = list(costs["paper"])
    if len(parts) == 2:  # one source: its figures are the dataset's
        parts = ["all"]
    lines = [
        "  cost on each box, from the stored positions (* the box of 'c'; the paper's Table I used the release's)",
        f"  {'box':<10}" + "".join(f"{name + ' cost return':>20}{'violating':>11}" for name in parts),
    ]
    for box, by_part in costs.items():
        cells = "".join(f"{by_part[p][0]:>20.2f}{by_part[p][1]:>11.3f}" for p in parts)
        lines.append(f"  {box + (' *' if box == ds.cost_box else ''):<10}{cells}")
    return lines
