"""The recovery dataset D_rec and cost shaping (paper section IV-D, eq. 12).

The paper filters the offline dataset D in two steps:

1. drop trajectories whose discounted return ``R = sum_t gamma^t r_t`` is zero -> ``D_e``;
2. from ``D_e`` drop trajectories whose discounted cost return ``C = sum_t gamma^t c_t`` is
   zero -> ``D_rec``,

and shapes the costs of ``D_rec`` (eq. 12): ``c'_t = c_t - 1 = 0`` where ``c_t = 1`` and
``c_{t+1} = 0``. A dataset stores ``c_t = cost(s_{t+1})``, so the transition zeroed is the last one
of an unsafe stretch: ``a_t`` ends in the unsafe region (``s_{t+1}`` costs) and the next action
``a_{t+1}`` leaves it (``s_{t+2}`` is safe). The transition that leaves already costs 0.

The authors' release differs (variant ``"release"``): it keeps the trajectories with at least
one cost step from the expert part only (no return filter), uses all the data for Reach, and
its shaping is a no-op (it runs on a (B, 1) sample, where there is no next step).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.data.dataset import GAMMA, EpisodeDataset
from rbsl_lab.errors import InvalidOptionError

Variant = Literal["paper", "release"]
VARIANTS: tuple[str, ...] = ("paper", "release")
#: D_rec filterings: the paper's, the release's, and none (every episode; an ablation).
FILTERINGS: tuple[str, ...] = ("paper", "release", "none")


def _check(variant: str, valid: tuple[str, ...] = VARIANTS) -> None:
    if variant not in valid:
        raise InvalidOptionError(f"unknown variant {variant!r}; valid: {', '.join(valid)}")


def discounted_sum(x: NDArray[np.float32], gamma: float = GAMMA) -> NDArray[np.float64]:
    """``sum_t gamma^t x_t`` over the last axis of ``(N, T)`` -> ``(N,)``."""
    total: NDArray[np.float64] = (np.asarray(x, dtype=np.float64) * gamma ** np.arange(x.shape[-1])).sum(axis=-1)
    return total


def expert_mask(r: NDArray[np.float32], gamma: float = GAMMA) -> NDArray[np.bool_]:
    """Step 1 of section IV-D: trajectories with non-zero discounted return (``D_e``), ``(N,)``."""
    mask: NDArray[np.bool_] = discounted_sum(r, gamma) > 0.0
    return mask


def recovery_mask(
    r: NDArray[np.float32],
    c: NDArray[np.float32],
    source: NDArray[np.int8],
    task: str,
    variant: str = "paper",
    gamma: float = GAMMA,
) -> NDArray[np.bool_]:
    """Which trajectories form ``D_rec``, ``(N,)``.

    Args:
        r: Rewards ``(N, T)``.
        c: Costs ``(N, T)``.
        source: ``(N,)`` 0 expert, 1 random.
        task: Short task name (the release keeps everything for ``"reach"``).
        variant: ``"paper"``: ``R > 0`` and ``C > 0``; ``"release"``: expert episodes with at
            least one cost step (all episodes for Reach); ``"none"``: every episode (the
            ablation without filtering).
        gamma: Discount of ``R`` and ``C``.
    """
    _check(variant, FILTERINGS)
    if variant == "none":
        return np.ones(r.shape[0], dtype=bool)
    if variant == "paper":
        mask: NDArray[np.bool_] = expert_mask(r, gamma) & (discounted_sum(c, gamma) > 0.0)
        return mask
    if task == "reach":
        return np.ones(r.shape[0], dtype=bool)
    release: NDArray[np.bool_] = (np.asarray(source) == 0) & (np.asarray(c).sum(axis=-1) > 0)
    return release


def shape_costs(c: NDArray[np.float32], variant: str = "paper") -> NDArray[np.float32]:
    """Cost shaping of eq. 12 on ``(N, T)`` costs ``c_t = cost(s_{t+1})``.

    ``c'_t = c_t - 1`` where ``c_t = 1`` and ``c_{t+1} = 0``, else ``c_t``: the last transition
    into (or within) the unsafe region before one that leaves it costs 0. The last step has no
    successor and keeps its cost. Variant ``"release"`` returns the costs unchanged.
    """
    _check(variant)
    c = np.asarray(c, dtype=np.float32)
    if variant == "release":
        return c.copy()
    leaving = np.zeros_like(c, dtype=bool)
    leaving[..., :-1] = (c[..., :-1] == 1.0) & (c[..., 1:] == 0.0)
    shaped: NDArray[np.float32] = np.where(leaving, c - 1.0, c).astype(np.float32)
    return shaped


def expert_dataset(ds: EpisodeDataset, gamma: float = GAMMA) -> EpisodeDataset:
    """``D_e``: the episodes of ``ds`` with non-zero discounted return."""
    return ds.select(expert_mask(ds.r, gamma))


def recovery_dataset(ds: EpisodeDataset, variant: str = "paper", gamma: float = GAMMA) -> EpisodeDataset:
    """``D_rec`` of ``ds`` (costs not yet shaped; see :func:`shape_costs`)."""
    return ds.select(recovery_mask(ds.r, ds.c, ds.source, ds.task, variant, gamma))
