"""The switching rule (paper eq. 5): act with pi_g unless it looks unsafe, then with pi_r.

a = pi_g(s, g)  if  Q_C(s, pi_g(s, g), g) <= l'   else  pi_r(s, g)
"""

from __future__ import annotations

import torch
from torch import Tensor


def switch(q_c: Tensor, limit: float) -> Tensor:
    """Which states hand over to the recovery policy: ``Q_C(s, pi_g(s, g), g) > l'``, ``(B,)`` bool."""
    return q_c > limit


def switched_action(a_goal: Tensor, a_recovery: Tensor, mask: Tensor) -> Tensor:
    """``a_recovery`` where ``mask`` else ``a_goal``; actions ``(B, A)``, mask ``(B,)``."""
    return torch.where(mask[:, None], a_recovery, a_goal)
