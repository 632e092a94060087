"""Expert-random mixtures: the paper's datasets 1-0, 0.5-0.5, 0.2-0.8, 0.1-0.9 and 0-1.

A mixture ``"e-r"`` holds a share ``e`` of expert episodes and ``r = 1 - e`` of random ones
(by episode count, hence also by transition count: all episodes have 50 steps). It takes the
first episodes of each source dataset, which are i.i.d. draws already, so a mixture is a pure
function of its inputs.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from rbsl_lab.data.dataset import EpisodeDataset
from rbsl_lab.errors import InvalidOptionError

#: The paper's mixtures (object tasks use the first four, Reach the last two).
PAPER_MIXTURES: tuple[str, ...] = ("1-0", "0.5-0.5", "0.2-0.8", "0.1-0.9", "0-1")


def parse_mixture(text: str) -> tuple[float, float]:
    """``"0.2-0.8"`` -> ``(0.2, 0.8)``.

    Raises:
        InvalidOptionError: unless the text is two non-negative numbers joined by ``-`` that sum
            to 1.
    """
    parts = text.strip().split("-")
    try:
        if len(parts) != 2:
            raise ValueError
        expert, rand = float(parts[0]), float(parts[1])
    except ValueError:
        raise InvalidOptionError(
            f"mixture {text!r} is not of the form EXPERT-RANDOM "
            f"(e.g. 0.5-0.5; the paper's: {', '.join(PAPER_MIXTURES)})"
        ) from None
    if not (math.isfinite(expert) and math.isfinite(rand)) or expert < 0 or rand < 0:
        raise InvalidOptionError(f"mixture {text!r}: shares must be non-negative")
    if abs(expert + rand - 1.0) > 1e-9:
        raise InvalidOptionError(f"mixture {text!r}: the shares sum to {expert + rand:g}, not 1")
    return expert, rand


def normalize_mixture(text: str) -> str:
    """The one spelling of a mixture: ``"0.10-0.90"`` and ``" 0.1-0.9"`` -> ``"0.1-0.9"``, ``"1.0-0"`` -> ``"1-0"``.

    Run directories, summaries and Table I's cells use it, so two spellings of one mixture are
    one cell, with the paper's numbers beside it.

    Raises:
        InvalidOptionError: as :func:`parse_mixture`.
    """
    expert, rand = parse_mixture(text)
    return f"{expert:g}-{rand:g}"


def check_sources(
    expert: EpisodeDataset, random: EpisodeDataset, names: tuple[str, str] = ("expert", "random")
) -> None:
    """Refuse mixture inputs whose ``source`` labels say they are not what they are passed as.

    Args:
        expert: Passed as the expert data: every episode must have ``source == 0``.
        random: Passed as the random data: every episode must have ``source == 1``.
        names: How to name the two inputs in the message (their paths).

    Raises:
        InvalidOptionError: swapped inputs, the same data twice, or a mixture given as an input.
    """
    for ds, want, other, name in ((expert, 0, 1, names[0]), (random, 1, 0, names[1])):
        kinds = set(np.unique(ds.source).tolist())
        label = ("expert", "random")[want]
        if kinds == {want}:
            continue
        if kinds == {other}:
            hint = "the same data twice?" if _same(expert, random) else "are --expert and --random swapped?"
            raise InvalidOptionError(
                f"{name}: holds {('expert', 'random')[other]} episodes (source {other}), "
                f"passed as the {label} data ({hint})"
            )
        raise InvalidOptionError(
            f"{name}: holds both expert and random episodes (a mixture), passed as the {label} data"
        )


def _same(a: EpisodeDataset, b: EpisodeDataset) -> bool:
    return a.n_episodes == b.n_episodes and bool(np.array_equal(a.u, b.u))


def mixture_counts(expert_share: float, n_expert: int, n_random: int, total: int | None = None) -> tuple[int, int]:
    """How many expert and random episodes a mixture takes.

    Args:
        expert_share: Share of expert episodes in [0, 1].
        n_expert: Expert episodes available.
        n_random: Random episodes available.
        total: Episodes wanted; default: the largest total the sources allow.

    Returns:
        ``(k_expert, k_random)`` with ``k_expert = round(total * expert_share)``.

    Raises:
        InvalidOptionError: if the sources hold too few episodes for ``total``.
    """
    if total is None:
        limits = []
        if expert_share > 0:
            limits.append(math.floor(n_expert / expert_share + 1e-9))
        if expert_share < 1:
            limits.append(math.floor(n_random / (1 - expert_share) + 1e-9))
        total = min(limits)
    k_expert = round(total * expert_share)
    k_random = total - k_expert
    if k_expert > n_expert or k_random > n_random:
        raise InvalidOptionError(
            f"a {total}-episode mixture needs {k_expert} expert and {k_random} random episodes; "
            f"only {n_expert} and {n_random} are available"
        )
    return k_expert, k_random


def mix(
    expert: EpisodeDataset,
    random: EpisodeDataset,
    mixture: str,
    total: int | None = None,
    names: tuple[str, str] = ("the expert data", "the random data"),
) -> EpisodeDataset:
    """The mixture ``"e-r"`` of an expert and a random dataset of the same task.

    Args:
        expert: Expert episodes (``source == 0``; checked, :func:`check_sources`).
        random: Random episodes (``source == 1``; checked).
        mixture: ``"EXPERT-RANDOM"`` shares, e.g. ``"0.5-0.5"`` (recorded in its normal spelling).
        total: Episodes in the mixture; default: as many as the sources allow.
        names: The inputs' names (paths) for error messages.

    Raises:
        InvalidOptionError: other tasks or cost boxes, inputs whose ``source`` labels do not fit,
            a mixture that does not parse, too few episodes.

    Returns:
        Expert episodes first, then random ones; ``meta`` records the sources.
    """
    if expert.task != random.task:
        raise InvalidOptionError(f"cannot mix tasks {expert.task!r} and {random.task!r}")
    if expert.cost_box != random.cost_box:
        raise InvalidOptionError(f"cannot mix cost boxes {expert.cost_box!r} and {random.cost_box!r}")
    check_sources(expert, random, names)
    share, _ = parse_mixture(mixture)
    mixture = normalize_mixture(mixture)
    k_e, k_r = mixture_counts(share, expert.n_episodes, random.n_episodes, total)
    parts = [expert.select(slice(0, k_e)), random.select(slice(0, k_r))]
    arrays: dict[str, Any] = {k: np.concatenate([p.arrays()[k] for p in parts]) for k in parts[0].arrays()}
    meta = {
        "policy": "mixture",
        "mixture": mixture,
        "sources": {
            "expert": {"episodes": k_e, "seed": expert.meta.get("seed"), "command": expert.meta.get("command")},
            "random": {"episodes": k_r, "seed": random.meta.get("seed"), "command": random.meta.get("command")},
        },
    }
    return replace(expert, meta=meta, **arrays)
