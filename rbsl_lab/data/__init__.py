"""Offline data: datasets, experts, collection, mixtures, D_rec and cost shaping.

The episode dataset and its on-disk format, scripted experts, parallel collection,
expert-random mixtures, the recovery dataset and cost shaping (paper section IV-D)::

    from rbsl_lab import data
    ds = data.load("datasets/push_expert.npz")        # validated on load
    mixed = data.mix(expert, random, "0.5-0.5")
    d_rec = data.recovery_dataset(mixed)                # D_rec (paper variant)
    c_shaped = data.shape_costs(d_rec.c)                # eq. 12
"""

from __future__ import annotations

from rbsl_lab.data.dataset import KEYS, DatasetError, EpisodeDataset, card_path, load, save, validate
from rbsl_lab.data.mixtures import PAPER_MIXTURES, mix, parse_mixture
from rbsl_lab.data.recovery import expert_dataset, recovery_dataset, recovery_mask, shape_costs

__all__ = [
    "KEYS",
    "PAPER_MIXTURES",
    "DatasetError",
    "EpisodeDataset",
    "card_path",
    "expert_dataset",
    "load",
    "mix",
    "parse_mixture",
    "recovery_dataset",
    "recovery_mask",
    "save",
    "shape_costs",
    "validate",
]
