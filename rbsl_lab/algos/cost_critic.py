"""The cost critic Q_C (paper eq. 9): the discounted probability of future violations.

    Q_C(s_t, a_t, g) = c_t + (1 - c_t) * gamma * Q_C(s_{t+1}, a_{t+1}, g)

A violating step ends the accumulation (the paper's form, default). The release's target is
``c_t + gamma * Q_C'(s_{t+1}, pi_r'(s_{t+1}))`` without the ``(1 - c_t)`` factor, clamped to
[0, 1 / (1 - gamma)] (``absorbing=False``). In both, ``a_{t+1}`` comes from the target recovery
policy, as in the release (the paper leaves it open).
"""

from __future__ import annotations

import torch
from torch import Tensor


def cost_q_target(c: Tensor, q_c_next: Tensor, gamma: float, absorbing: bool = True) -> Tensor:
    """The regression target of Q_C, ``(B,)``.

    Args:
        c: Costs ``c_t`` in {0, 1} ``(B,)`` (after cost shaping, eq. 12, on D_rec).
        q_c_next: ``Q_C'(s_{t+1}, a_{t+1}, g)`` ``(B,)`` from the target network.
        gamma: Discount.
        absorbing: Paper form ``c + (1 - c) gamma Q'`` if true, else ``c + gamma Q'``.

    Returns:
        The target, clamped to ``[0, 1 / (1 - gamma)]`` and detached.
    """
    if absorbing:
        y = c + (1.0 - c) * gamma * q_c_next
    else:
        y = c + gamma * q_c_next
    return torch.clamp(y, 0.0, 1.0 / (1.0 - gamma)).detach()


def constraint_limit(limit: float, gamma: float, horizon: int) -> float:
    """The episode limit ``l`` on the per-step discounted scale of Q_C (the release's l').

    ``l' = l * (1 - gamma^T) / (1 - gamma) / T``: 1.5 violations per 50-step episode at
    gamma 0.98 gives 0.954.
    """
    return limit * (1.0 - gamma**horizon) / (1.0 - gamma) / horizon
