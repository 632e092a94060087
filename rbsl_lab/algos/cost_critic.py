"""The cost critic Q_C (paper eq. 9) and the constraint limit on its scale.

    Q_C(s_t, a_t, g) = c_t + (1 - c_t) * gamma * Q_C(s_{t+1}, a_{t+1}, g)

A violating step ends the accumulation (the paper's form, default): Q_C is the discounted
probability of a future violation, in [0, 1]. The release's target is
``c_t + gamma * Q_C'(s_{t+1}, pi_r'(s_{t+1}))`` without the ``(1 - c_t)`` factor
(``absorbing=False``): a discounted count of violations, in [0, 1 / (1 - gamma)]. In both,
``a_{t+1}`` comes from the target recovery policy, as in the release (the paper leaves it open).

The limit ``l`` of eq. 5 and eq. 10 is stated in violations per episode (the paper's 1.5); Q_C
needs it on its own per-step scale. :func:`constraint_limit` converts it for either form under
one model: violations at a constant rate ``p = l / T`` per step.
"""

from __future__ import annotations

import torch
from torch import Tensor


def q_c_max(gamma: float, absorbing: bool) -> float:
    """The largest value Q_C can take: 1 (absorbing form) or ``1 / (1 - gamma)`` (the release's)."""
    return 1.0 if absorbing else 1.0 / (1.0 - gamma)


def cost_q_target(c: Tensor, q_c_next: Tensor, gamma: float, absorbing: bool = True) -> Tensor:
    """The regression target of Q_C (eq. 9), ``(B,)``.

    Args:
        c: Costs ``c_t`` in {0, 1} ``(B,)`` (after cost shaping, eq. 12, on D_rec).
        q_c_next: ``Q_C'(s_{t+1}, a_{t+1}, g)`` ``(B,)`` from the target network.
        gamma: Discount.
        absorbing: Paper form ``c + (1 - c) gamma Q'`` if true, else ``c + gamma Q'``.

    Returns:
        The target, clamped to ``[0, q_c_max(gamma, absorbing)]`` and detached.
    """
    if absorbing:
        y = c + (1.0 - c) * gamma * q_c_next
    else:
        y = c + gamma * q_c_next
    return torch.clamp(y, 0.0, q_c_max(gamma, absorbing)).detach()


def constraint_limit(limit: float, gamma: float, horizon: int, absorbing: bool) -> float:
    """The episode limit ``l`` (violations per episode) on the per-step scale of Q_C.

    Both forms take what Q_C would be at the start of an episode whose steps violate
    independently with probability ``p = l / T``:

    * release form (``absorbing=False``, a discounted count):
      ``l' = sum_t gamma^t p = l (1 - gamma^T) / ((1 - gamma) T)``; 0.954 at l = 1.5, T = 50,
      gamma = 0.98 (the release's own conversion);
    * paper form (``absorbing=True``, eq. 9, the discounted probability of a first violation):
      ``l' = sum_t gamma^t (1 - p)^t p = p (1 - (gamma (1 - p))^T) / (1 - gamma (1 - p))``; 0.559
      at the same values.

    Args:
        limit: ``l`` in violations per episode, ``0 <= l <= T``.
        gamma: Discount.
        horizon: Episode length ``T``.
        absorbing: Which Q_C form the threshold is for.

    Returns:
        ``l'``.
    """
    p = limit / horizon
    if not absorbing:
        return p * (1.0 - gamma**horizon) / (1.0 - gamma)
    keep = gamma * (1.0 - p)
    return p * (1.0 - keep**horizon) / (1.0 - keep)
