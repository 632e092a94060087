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


def check_card_sources(card: dict[str, Any], ds: EpisodeDataset, path: Path) -> None:
    """Refuse a card whose policy or episode counts say another source than the arrays' ``source``.

    A card's ``policy`` (``expert`` or ``random``) and its ``expert_episodes`` /
    ``random_episodes`` are not covered by its checksum (that is of the arrays), so an edited
    card could call expert data random; this compares them with the arrays.

    Raises:
        DatasetError: naming the card, what it says and what the arrays hold.
    """
    from rbsl_lab.data.dataset import DatasetError

    expert = int(np.sum(ds.source == 0))
    random = int(np.sum(ds.source == 1))
    cpath = card_path(path)
    policy = card.get("policy")
    if policy in ("expert", "random") and (expert if policy == "random" else random):
        other = "expert" if policy == "random" else "random"
        raise DatasetError(
            f"{cpath}: the card says policy {policy!r}, but {expert if policy == 'random' else random} of the "
            f"{ds.n_episodes} episodes' arrays come from the {other} policy (source column)"
        )
    for key, count in (("expert_episodes", expert), ("random_episodes", random)):
        if key in card and card[key] != count:
            raise DatasetError(f"{cpath}: the card says {key} {card[key]!r}, the arrays hold {count}")


def _card_problem(card: dict[str, Any]) -> str | None:
    """What makes a card's listed fields unusable (a statistic that is not a number...), or ``None``."""
    for key in ("task", "policy", "mixture"):
        if key in card and card[key] is not None and not isinstance(card[key], str):
            return f"the card's {key} is {card[key]!r}, not a string"
    for key in ("episodes", *STAT_KEYS):
        value = card.get(key)
        if key in card and (not isinstance(value, int | float) or isinstance(value, bool) or value != value):
            return f"the card's {key} is {value!r}, not a number"
    return None


def list_datasets(directory: Path | None = None) -> list[dict[str, Any]]:
    """One row per ``.npz`` in ``directory`` (default: the shipped folder), each loaded and checked.

    Every file is loaded (:func:`rbsl_lab.data.load`: the arrays against the card's checksum)
    and its card's figures checked, so an empty, cut, pickled or foreign file (a link to
    ``/etc/passwd``), or a card whose ``success_rate`` is ``"high"``, gets a row with
    ``error`` saying why it fails, never the card's claims.
    """
    from rbsl_lab.data.dataset import DatasetError, load, pending_cards

    directory = directory or shipped_datasets_dir()
    rows: list[dict[str, Any]] = []
    for path in sorted(directory.glob("*.npz")):
        if path.name.startswith("."):
            continue
        try:
            row: dict[str, Any] = {"file": path.name, "size_mb": path.stat().st_size / 1e6}
        except OSError:
            rows.append({"file": path.name, "size_mb": 0.0, "error": "unreadable (a broken link?)"})
            continue
        if pending_cards(path):
            row["problem"] = "a write of it was interrupted; 'rbsl-lab datasets info' on it completes it"
            rows.append(row)
            continue
        try:
            ds = load(path)
            card = json.loads(card_path(path).read_text())
            problem = _card_problem(card)
            if problem is not None:
                raise DatasetError(f"{card_path(path)}: {problem}")
            check_card_sources(card, ds, path)
        except (DatasetError, OSError, ValueError) as exc:
            row["error"] = " ".join(str(exc).split()).replace(f"{path}: ", "").replace(f"{card_path(path)}: ", "card: ")
            rows.append(row)
            continue
        for key in ("task", "policy", "mixture"):
            row[key] = card.get(key) if isinstance(card.get(key), str) else None
        row["episodes"] = ds.n_episodes
        for key in STAT_KEYS:
            row[key] = card.get(key)
        rows.append(row)
    return rows


def format_listing(rows: list[dict[str, Any]]) -> str:
    """The rows of :func:`list_datasets` as a text table."""
    if not rows:
        return "no datasets found"
    head = f"{'file':<30}{'task':<14}{'policy':<10}{'episodes':>9}{'success':>9}{'cost ret':>10}{'viol.':>7}{'MB':>7}"
    lines = [head]
    for r in rows:
        if "error" in r:
            lines.append(f"{r['file']:<30}(fails to load: {r['error']})")
            continue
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
    check_card_sources(card, ds, path)
    problem = _card_problem(card)
    if problem is not None:
        from rbsl_lab.data.dataset import DatasetError

        raise DatasetError(f"{card_path(path)}: {problem}")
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
