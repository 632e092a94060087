"""WGCSL's composed weight (paper eq. 7) and its advantage threshold.

    w_{t,t'} = gamma^(t' - t) * clip(exp(A), 0, 10) * eps(A),   eps(A) = 1 if A > A_hat else 0.05

with ``A = r + gamma * V(s', g') - V(s, g')`` and ``V(s, g) = Q(s, pi(s, g), g)``. ``A_hat`` is the
K-th percentile of a FIFO queue of recent advantages (AWGCSL: 50,000 of them), and K rises by
``baw_delta`` after every batch up to ``baw_max`` = 80 ("best-advantage weighting": early on
every sample counts, later only the best 20% get full weight). The RbSL release drops eps(A)
(``use_eps=False``). AWGCSL uses ``gamma^(t' - t - 1)``: a constant factor gamma, which the
optimiser does not notice.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor


def advantage(r: Tensor, v_next: Tensor, v: Tensor, gamma: float) -> Tensor:
    """One-step advantage ``A = r + gamma * V(s') - V(s)``, all ``(B,)``."""
    return r + gamma * v_next - v


def wgcsl_weights(
    adv: Tensor,
    offset: Tensor,
    gamma: float,
    threshold: float,
    adv_clip: float = 10.0,
    eps: float = 0.05,
    use_eps: bool = True,
) -> Tensor:
    """The weight of eq. 7 for a batch.

    Args:
        adv: Advantages ``(B,)``.
        offset: ``t' - t`` of each relabelled goal ``(B,)`` (0 for an original goal).
        gamma: Discount.
        threshold: ``A_hat``.
        adv_clip: Upper clip of ``exp(A)`` (10).
        eps: Weight factor of samples with ``A <= A_hat`` (0.05).
        use_eps: Apply the eps(A) factor (the RbSL release does not).

    Returns:
        Weights ``(B,)``, detached.
    """
    w = torch.pow(torch.as_tensor(gamma, dtype=adv.dtype), offset.to(adv.dtype))
    w = w * torch.clamp(torch.exp(adv), 0.0, adv_clip)
    if use_eps:
        w = w * torch.where(adv > threshold, torch.ones_like(adv), torch.full_like(adv, eps))
    return w.detach()


class AdvantageQueue:
    """A FIFO of recent advantages and the rising percentile threshold ``A_hat`` of eq. 7.

    Args:
        size: Capacity (AWGCSL: 50,000).
        baw_delta: Percentile increase per batch (0.15 for Reach, 0.01 otherwise).
        baw_max: Final percentile (80).
    """

    def __init__(self, size: int = 50_000, baw_delta: float = 0.01, baw_max: float = 80.0) -> None:
        self.size, self.baw_delta, self.baw_max = size, baw_delta, baw_max
        self.buffer = torch.zeros(size)
        self.count = 0
        self.head = 0
        self.percentile = 0.0

    def update(self, adv: Tensor) -> float:
        """Push a batch ``(B,)``, raise the percentile, return the new threshold ``A_hat``."""
        adv = adv.detach().reshape(-1).float()
        n = min(adv.shape[0], self.size)
        adv = adv[-n:]
        idx = (self.head + torch.arange(n)) % self.size
        self.buffer[idx] = adv
        self.head = (self.head + n) % self.size
        self.count = min(self.count + n, self.size)
        self.percentile = min(self.percentile + self.baw_delta, self.baw_max)
        return self.threshold()

    def threshold(self) -> float:
        """The current K-th percentile of the stored advantages (-inf while empty).

        Linear interpolation between order statistics, as ``torch.quantile``, but with a
        partial sort (``np.partition``): ten times faster on 50,000 values.
        """
        if self.count == 0:
            return float("-inf")
        values = self.buffer[: self.count].numpy()
        pos = self.percentile / 100.0 * (self.count - 1)
        lo, hi = int(np.floor(pos)), int(np.ceil(pos))
        part = np.partition(values, (lo, hi))
        return float(part[lo] + (pos - lo) * (float(part[hi]) - float(part[lo])))

    def state_dict(self) -> dict[str, object]:
        """Everything needed to resume."""
        return {"buffer": self.buffer.clone(), "count": self.count, "head": self.head, "percentile": self.percentile}

    def load_state_dict(self, state: dict[str, object]) -> None:
        """Restore :meth:`state_dict`."""
        buf = state["buffer"]
        assert isinstance(buf, Tensor)
        self.buffer = buf.clone()
        self.count = int(state["count"])  # type: ignore[call-overload]
        self.head = int(state["head"])  # type: ignore[call-overload]
        self.percentile = float(state["percentile"])  # type: ignore[arg-type]


def td3bc_term(q_pi: Tensor, alpha: float) -> Tensor:
    """The Q term of eq. 8: ``-alpha / mean|Q| * mean Q(s, pi(s, g'), g')``.

    Args:
        q_pi: ``Q(s, pi(s, g'), g')`` ``(B,)``, differentiable through pi.
        alpha: The trade-off (release: per task and mixture, see REFERENCE section 3).

    Returns:
        A scalar to add to the weighted regression loss (0 when ``alpha == 0``).
    """
    if alpha == 0.0:
        return q_pi.new_zeros(())
    scale = alpha / q_pi.abs().mean().detach().clamp_min(1e-6)
    return -scale * q_pi.mean()
