"""Networks and input normalisation shared by every algorithm.

All networks are MLPs with ReLU hidden layers and Xavier-uniform initialisation, fed with
``[norm(o), norm(g)]`` (plus the action for critics), as in the release: observations are clipped
to +-200, then standardised with a mean and standard deviation and clipped to +-5. Offline, the
data never change, so the statistics are computed once from the whole dataset (the release
keeps running statistics of the batches it samples from the same buffer instead).
"""

from __future__ import annotations

import copy
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TypeVar

import torch
from torch import Tensor, nn

OBS_CLIP = 200.0
NORM_CLIP = 5.0


class Normalizer(nn.Module):
    """Fixed standardisation ``clip((clip(x, +-200) - mean) / std, +-5)``.

    Args:
        mean: Per-feature mean ``(D,)``.
        std: Per-feature standard deviation ``(D,)`` (floored at 1e-2, as in the release).
    """

    def __init__(self, mean: Tensor, std: Tensor) -> None:
        super().__init__()
        self.mean: Tensor
        self.std: Tensor
        self.register_buffer("mean", mean.float().clone())
        self.register_buffer("std", torch.clamp(std.float(), min=1e-2))

    @classmethod
    def fit(cls, x: Tensor) -> Normalizer:
        """Statistics of samples ``(..., D)`` (after clipping to +-200)."""
        flat = torch.clamp(x.reshape(-1, x.shape[-1]).double(), -OBS_CLIP, OBS_CLIP)
        return cls(flat.mean(0), flat.std(0, unbiased=False))

    def forward(self, x: Tensor) -> Tensor:
        """Normalise ``(..., D)``."""
        x = torch.clamp(x, -OBS_CLIP, OBS_CLIP)
        return torch.clamp((x - self.mean) / self.std, -NORM_CLIP, NORM_CLIP)


def mlp(in_dim: int, out_dim: int, hidden: int, layers: int) -> nn.Sequential:
    """``layers`` hidden ReLU layers of width ``hidden``, then a linear output (Xavier init)."""
    mods: list[nn.Module] = []
    d = in_dim
    for _ in range(layers):
        mods += [nn.Linear(d, hidden), nn.ReLU()]
        d = hidden
    mods.append(nn.Linear(d, out_dim))
    net = nn.Sequential(*mods)
    for m in net:
        if isinstance(m, nn.Linear):
            nn.init.xavier_uniform_(m.weight)
            nn.init.zeros_(m.bias)
    return net


class Actor(nn.Module):
    """Deterministic goal-conditioned policy ``pi(s, g) = tanh(f([norm o, norm g]))`` in [-1, 1]^A.

    Args:
        obs_norm: Observation normaliser.
        goal_norm: Goal normaliser.
        act_dim: Action size (4).
        hidden: Hidden width.
        layers: Hidden layers.
    """

    def __init__(self, obs_norm: Normalizer, goal_norm: Normalizer, act_dim: int, hidden: int, layers: int) -> None:
        super().__init__()
        self.obs_norm, self.goal_norm = obs_norm, goal_norm
        in_dim = int(obs_norm.mean.shape[0]) + int(goal_norm.mean.shape[0])
        self.net = mlp(in_dim, act_dim, hidden, layers)

    def forward(self, o: Tensor, g: Tensor) -> Tensor:
        """Actions ``(B, A)`` for observations ``(B, D)`` and goals ``(B, 3)``."""
        out: Tensor = torch.tanh(self.net(torch.cat([self.obs_norm(o), self.goal_norm(g)], dim=-1)))
        return out


class Critic(nn.Module):
    """Goal-conditioned action value ``Q(s, a, g) = f([norm o, norm g, a])``.

    Args:
        obs_norm: Observation normaliser.
        goal_norm: Goal normaliser.
        act_dim: Action size (4).
        hidden: Hidden width.
        layers: Hidden layers.
    """

    def __init__(self, obs_norm: Normalizer, goal_norm: Normalizer, act_dim: int, hidden: int, layers: int) -> None:
        super().__init__()
        self.obs_norm, self.goal_norm = obs_norm, goal_norm
        in_dim = int(obs_norm.mean.shape[0]) + int(goal_norm.mean.shape[0]) + act_dim
        self.net = mlp(in_dim, 1, hidden, layers)

    def forward(self, o: Tensor, g: Tensor, a: Tensor) -> Tensor:
        """Values ``(B,)``."""
        out: Tensor = self.net(torch.cat([self.obs_norm(o), self.goal_norm(g), a], dim=-1)).squeeze(-1)
        return out


M = TypeVar("M", bound=nn.Module)


def target_copy(net: M) -> M:
    """A frozen copy of ``net`` to serve as its target network."""
    return copy.deepcopy(net).requires_grad_(False)


@contextmanager
def frozen(*modules: nn.Module) -> Iterator[None]:
    """Critics seen by an actor's loss: gradients flow through them to the actor, not into them."""
    for m in modules:
        m.requires_grad_(False)
    try:
        yield
    finally:
        for m in modules:
            m.requires_grad_(True)


@torch.no_grad()
def polyak(target: nn.Module, source: nn.Module, tau: float) -> None:
    """``target <- tau * target + (1 - tau) * source`` (the release's Polyak coefficient 0.95)."""
    for t, s in zip(target.parameters(), source.parameters(), strict=True):
        t.mul_(tau).add_(s, alpha=1.0 - tau)
