"""Networks and input normalisation shared by every algorithm.

All networks are MLPs with ReLU hidden layers and Xavier-uniform initialisation, fed with
``[norm(o), norm(g)]`` (plus the action for critics), as in the release: observations are clipped
to +-200, then standardised with a mean and standard deviation and clipped to +-5. Offline, the
data never change, so the statistics are computed once from the whole dataset (the release
keeps running statistics of the batches it samples from the same buffer instead).

Speed (``benchmarks/update_speed.py``): the ReLUs work in place (no fresh activation buffer per
layer; the same floats), and the networks of one side share one normalised input
(:meth:`Actor.features`) instead of normalising the same batch once per network. With
:func:`set_bf16` the hidden layers run under bfloat16 autocast while the weights, the output
layer (the Q heads and the actor's pre-tanh layer) and every loss stay float32
(``TrainConfig.bf16``, off by default: it changes the floats). With :func:`set_onednn` the
linear layers run on oneDNN's float32 kernels instead of MKL's (``TrainConfig.onednn``, off by
default: the same math summed in another order).
"""

from __future__ import annotations

import copy
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TypeVar

import torch
from torch import Tensor, nn

from rbsl_lab.algos import onednn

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


class MLP(nn.Sequential):
    """A stack of layers that can run under bfloat16 autocast or on oneDNN's float32 kernels.

    The state dict is that of the plain ``nn.Sequential`` (``0.weight``, ...). With ``bf16`` and
    ``onednn`` false (the default) the forward pass is exactly ``nn.Sequential``'s. ``bf16`` runs
    the hidden layers under bfloat16 autocast; ``onednn`` runs the linear layers on
    :mod:`rbsl_lab.algos.onednn` (with both on, the output layer only).
    """

    bf16: bool = False
    onednn: bool = False

    def _head(self, head: nn.Module, x: Tensor) -> Tensor:
        if self.onednn and isinstance(head, nn.Linear):
            return onednn.linear(x, head.weight, head.bias)
        y: Tensor = head(x)
        return y

    def forward(self, x: Tensor) -> Tensor:
        """Outputs ``(B, out_dim)`` for inputs ``(B, in_dim)``; float32 either way."""
        if not self.bf16:
            if self.onednn:
                for m in self:
                    x = onednn.linear(x, m.weight, m.bias) if isinstance(m, nn.Linear) else m(x)
                return x
            for m in self:  # nn.Sequential's forward
                x = m(x)
            return x
        *body, head = list(self)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            for m in body:
                x = m(x)
        return self._head(head, x.float())


def mlp(in_dim: int, out_dim: int, hidden: int, layers: int) -> MLP:
    """``layers`` hidden ReLU layers of width ``hidden``, then a linear output (Xavier init)."""
    mods: list[nn.Module] = []
    d = in_dim
    for _ in range(layers):
        mods += [nn.Linear(d, hidden), nn.ReLU(inplace=True)]
        d = hidden
    mods.append(nn.Linear(d, out_dim))
    net = MLP(*mods)
    for m in net:
        if isinstance(m, nn.Linear):
            nn.init.xavier_uniform_(m.weight)
            nn.init.zeros_(m.bias)
    return net


def set_bf16(module: nn.Module, on: bool) -> None:
    """Run the hidden layers of every :class:`MLP` inside ``module`` under bfloat16 autocast or not."""
    for m in module.modules():
        if isinstance(m, MLP):
            m.bf16 = on


def set_onednn(module: nn.Module, on: bool) -> None:
    """Run the linear layers of every :class:`MLP` inside ``module`` on oneDNN's kernels or not.

    Raises:
        InvalidOptionError: ``on`` with a torch build that lacks oneDNN.
    """
    if on:
        onednn.require()
    for m in module.modules():
        if isinstance(m, MLP):
            m.onednn = on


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

    def features(self, o: Tensor, g: Tensor) -> Tensor:
        """The normalised input ``[norm o, norm g]`` ``(B, D + 3)``, shared by a side's networks."""
        return torch.cat([self.obs_norm(o), self.goal_norm(g)], dim=-1)

    def act(self, x: Tensor) -> Tensor:
        """Actions ``(B, A)`` for :meth:`features` ``x`` ``(B, D + 3)``."""
        out: Tensor = torch.tanh(self.net(x))
        return out

    def forward(self, o: Tensor, g: Tensor) -> Tensor:
        """Actions ``(B, A)`` for observations ``(B, D)`` and goals ``(B, 3)``."""
        return self.act(self.features(o, g))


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

    def features(self, o: Tensor, g: Tensor) -> Tensor:
        """The normalised input ``[norm o, norm g]`` ``(B, D + 3)`` (as :meth:`Actor.features`)."""
        return torch.cat([self.obs_norm(o), self.goal_norm(g)], dim=-1)

    def value(self, x: Tensor, a: Tensor) -> Tensor:
        """Values ``(B,)`` for inputs ``x`` ``(B, D + 3)`` (:meth:`Actor.features`) and actions ``(B, A)``."""
        out: Tensor = self.net(torch.cat([x, a], dim=-1)).squeeze(-1)
        return out

    def forward(self, o: Tensor, g: Tensor, a: Tensor) -> Tensor:
        """Values ``(B,)``."""
        return self.value(self.features(o, g), a)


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
