"""Recovery filtering (D_e, D_rec), cost shaping (eq. 12) and mixtures, exact on hand-made episodes."""

from __future__ import annotations

import numpy as np
import pytest

from rbsl_lab.data.dataset import EpisodeDataset
from rbsl_lab.data.mixtures import mix, mixture_counts, parse_mixture
from rbsl_lab.data.recovery import (
    discounted_sum,
    expert_mask,
    recovery_dataset,
    recovery_mask,
    shape_costs,
)
from rbsl_lab.errors import InvalidOptionError

# Five hand-made trajectories of horizon 4 (rewards r, costs c):
#   0: reaches the goal, never unsafe            -> in D_e, not in D_rec
#   1: reaches the goal after passing the box    -> in D_e and D_rec
#   2: never reaches the goal, unsafe            -> not in D_e
#   3: never reaches, safe                       -> neither
#   4: reaches the goal, ends inside the box     -> in D_e and D_rec
R = np.array(
    [[0, 0, 1, 1], [0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 0, 0], [0, 1, 1, 0]],
    dtype=np.float32,
)
C = np.array(
    [[0, 0, 0, 0], [0, 1, 1, 0], [1, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]],
    dtype=np.float32,
)
SOURCE = np.array([0, 0, 1, 1, 1], dtype=np.int8)


def test_discounted_sum_exact() -> None:
    got = discounted_sum(R, gamma=0.5)
    np.testing.assert_allclose(got, [0.25 + 0.125, 0.125, 0.0, 0.0, 0.5 + 0.25])


def test_expert_mask_drops_zero_return() -> None:
    assert expert_mask(R).tolist() == [True, True, False, False, True]


def test_paper_recovery_mask() -> None:
    assert recovery_mask(R, C, SOURCE, "push", "paper").tolist() == [False, True, False, False, True]


def test_release_recovery_mask_keeps_expert_with_cost() -> None:
    # release: expert part only (source 0) with at least one cost step, no return filter
    assert recovery_mask(R, C, SOURCE, "push", "release").tolist() == [False, True, False, False, False]
    # ... and Reach keeps everything
    assert recovery_mask(R, C, SOURCE, "reach", "release").tolist() == [True] * 5


def test_shape_costs_eq12() -> None:
    c = np.array([[1, 1, 0, 1, 0, 0], [0, 1, 0, 0, 1, 1], [1, 0, 1, 0, 1, 1]], dtype=np.float32)
    expected = np.array([[1, 0, 0, 0, 0, 0], [0, 0, 0, 0, 1, 1], [0, 0, 0, 0, 1, 1]], dtype=np.float32)
    shaped = shape_costs(c)
    np.testing.assert_array_equal(shaped, expected)
    assert shaped.dtype == np.float32
    np.testing.assert_array_equal(c[0], [1, 1, 0, 1, 0, 0])  # input untouched


def test_shape_costs_release_is_noop() -> None:
    c = C.copy()
    np.testing.assert_array_equal(shape_costs(c, "release"), C)


def test_unknown_variant() -> None:
    with pytest.raises(InvalidOptionError, match="paper, release"):
        shape_costs(C, "bogus")


def _tiny(n: int, source: int) -> EpisodeDataset:
    """A dataset of ``n`` Push episodes whose actions tag the episode index (no physics)."""
    t = 50
    o = np.zeros((n, t + 1, 37), np.float32)
    u = np.zeros((n, t, 4), np.float32)
    u[:, :, 0] = np.arange(n, dtype=np.float32)[:, None] / 100
    return EpisodeDataset(
        task="push",
        o=o,
        ag=np.zeros((n, t + 1, 3), np.float32),
        g=np.ones((n, t, 3), np.float32),
        u=u,
        r=np.zeros((n, t), np.float32),
        c=np.zeros((n, t), np.float32),
        source=np.full(n, source, np.int8),
        obstacle=np.zeros((n, 3), np.float32),
        seed=np.arange(n, dtype=np.int64),
        meta={"seed": source},
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("1-0", (1.0, 0.0)),
        ("0.5-0.5", (0.5, 0.5)),
        ("0.2-0.8", (0.2, 0.8)),
        ("0.1-0.9", (0.1, 0.9)),
        ("0-1", (0.0, 1.0)),
    ],
)
def test_parse_paper_mixtures(text: str, expected: tuple[float, float]) -> None:
    assert parse_mixture(text) == expected


@pytest.mark.parametrize("bad", ["0.5-0.6", "0.5", "a-b", "-0.5-1.5", "1-0-0", ""])
def test_parse_mixture_rejects(bad: str) -> None:
    with pytest.raises(InvalidOptionError):
        parse_mixture(bad)


@pytest.mark.parametrize(
    ("mixture", "total", "counts"),
    [
        ("1-0", 10, (10, 0)),
        ("0.5-0.5", 10, (5, 5)),
        ("0.2-0.8", 10, (2, 8)),
        ("0.1-0.9", 10, (1, 9)),
        ("0-1", 10, (0, 10)),
    ],
)
def test_mixture_fractions_exact(mixture: str, total: int, counts: tuple[int, int]) -> None:
    expert, rand = _tiny(12, 0), _tiny(12, 1)
    m = mix(expert, rand, mixture, total=total)
    assert m.n_episodes == total
    assert ((m.source == 0).sum(), (m.source == 1).sum()) == counts
    # the first k episodes of each source, experts first
    np.testing.assert_array_equal(m.u[: counts[0], 0, 0], np.arange(counts[0], dtype=np.float32) / 100)
    np.testing.assert_array_equal(m.u[counts[0] :, 0, 0], np.arange(counts[1], dtype=np.float32) / 100)
    assert m.meta["mixture"] == mixture
    assert m.meta["sources"]["expert"]["episodes"] == counts[0]


def test_mixture_default_total_uses_what_fits() -> None:
    assert mixture_counts(0.2, 100, 100) == (25, 100)
    assert mixture_counts(0.5, 100, 60) == (60, 60)
    assert mixture_counts(1.0, 7, 0) == (7, 0)
    with pytest.raises(InvalidOptionError, match="only 3 and 100"):
        mixture_counts(0.5, 3, 100, total=10)


def test_recovery_dataset_selects_episodes() -> None:
    ds = _tiny(5, 0)
    r = np.zeros((5, 50), np.float32)
    c = np.zeros((5, 50), np.float32)
    r[[0, 1, 4], -1] = 1
    c[[1, 2, 4], 10] = 1
    from dataclasses import replace

    ds = replace(ds, r=r, c=c)
    rec = recovery_dataset(ds)
    np.testing.assert_array_equal(rec.seed, [1, 4])
