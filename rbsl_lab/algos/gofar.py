"""GoFAR, the chi^2 form (Ma et al. 2022): goal-conditioned f-advantage regression.

A state-value function is trained on the dual of the occupancy-matching problem,

    L_V = (1 - gamma) * V(s_0, g) + E[(r + gamma * V'(s', g) - V(s, g) + 1)^2],

and the policy by weighted regression, ``mean(w * ||pi(s, g) - a||^2)`` with
``w = relu(e + 1)``, ``e = r + gamma * V'(s', g) - V(s, g)``. The reward is the logit of a
discriminator that tells goal-reaching pairs ``(g, g)`` from the data's ``(phi(s), g)``
(3 x 256 tanh, binary cross-entropy plus a gradient penalty, its own updates every cycle).
GoFAR uses no hindsight relabelling.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from rbsl_lab.algos.batch import Batch
from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.algos.nets import Actor, Normalizer, mlp, polyak, target_copy


def gofar_value_loss(v0: Tensor, v: Tensor, v_next: Tensor, r: Tensor, gamma: float) -> Tensor:
    """``(1 - gamma) * mean V(s_0) + mean((r + gamma V'(s') - V(s) + 1)^2)``; all inputs ``(B,)``."""
    e = r + gamma * v_next.detach() - v
    loss: Tensor = (1.0 - gamma) * v0.mean() + ((e + 1.0) ** 2).mean()
    return loss


def gofar_weights(r: Tensor, v_next: Tensor, v: Tensor, gamma: float) -> Tensor:
    """The chi^2 policy weight ``relu(r + gamma V'(s') - V(s) + 1)``, ``(B,)``, detached."""
    return torch.relu(r + gamma * v_next - v + 1.0).detach()


def discriminator_reward(logits: Tensor) -> Tensor:
    """GoFAR's reward ``log D - log(1 - D)`` for ``D = sigmoid(logits)``, ``(B,)``, detached.

    That is the logit itself; computing it through the sigmoid (as GoFAR's code does) turns
    logits beyond about +-16 into infinities in float32, so it is returned directly.
    """
    return logits.detach()


class Discriminator(nn.Module):
    """``D(phi(s), g)``: logits of "this pair reaches its goal", on normalised goals.

    Args:
        goal_norm: Goal normaliser.
        hidden: Hidden width (256 in GoFAR).
        layers: Hidden tanh layers (3 in GoFAR).
    """

    def __init__(self, goal_norm: Normalizer, hidden: int, layers: int = 3) -> None:
        super().__init__()
        self.goal_norm = goal_norm
        mods: list[nn.Module] = []
        d = 6
        for _ in range(layers):
            mods += [nn.Linear(d, hidden), nn.Tanh()]
            d = hidden
        mods.append(nn.Linear(d, 1))
        self.trunk = nn.Sequential(*mods)

    def pairs(self, achieved: Tensor, goal: Tensor) -> Tensor:
        """Normalised input pairs ``(B, 6)``."""
        return torch.cat([self.goal_norm(achieved), self.goal_norm(goal)], dim=-1)

    def forward(self, pairs: Tensor) -> Tensor:
        """Logits ``(B,)`` of normalised pairs ``(B, 6)``."""
        out: Tensor = self.trunk(pairs).squeeze(-1)
        return out


def gradient_penalty(disc: Discriminator, positive: Tensor, negative: Tensor, weight: float, u: Tensor) -> Tensor:
    """``weight * mean((||grad D(x)|| - 1)^2)`` at ``x = u * positive + (1 - u) * negative``.

    Args:
        disc: The discriminator.
        positive: Normalised positive pairs ``(B, 6)``.
        negative: Normalised negative pairs ``(B, 6)``.
        weight: The penalty weight (0.01).
        u: Mixing coefficients ``(B, 1)`` in [0, 1].
    """
    mixed = (u * positive + (1.0 - u) * negative).detach().requires_grad_(True)
    out = disc(mixed)
    (grad,) = torch.autograd.grad(out.sum(), mixed, create_graph=True)
    pen: Tensor = weight * ((grad.norm(2, dim=1) - 1.0) ** 2).mean()
    return pen


class GoFAR(nn.Module):
    """GoFAR's policy, value function (with target) and discriminator.

    Args:
        cfg: The run config (``lr_goal`` for actor and value, ``disc_lr``, ``grad_penalty``).
        obs_norm: Observation normaliser.
        goal_norm: Goal normaliser.
        generator: Torch generator (gradient-penalty mixing).
        act_dim: Action size.
    """

    def __init__(
        self,
        cfg: TrainConfig,
        obs_norm: Normalizer,
        goal_norm: Normalizer,
        generator: torch.Generator,
        act_dim: int = 4,
    ) -> None:
        super().__init__()
        self.cfg, self.generator = cfg, generator
        self.obs_norm, self.goal_norm = obs_norm, goal_norm
        self.actor = Actor(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        in_dim = int(obs_norm.mean.shape[0]) + 3
        self.value = mlp(in_dim, 1, cfg.hidden, cfg.layers)
        self.value_target = target_copy(self.value)
        self.disc = Discriminator(goal_norm, cfg.disc_hidden)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr_goal, fused=True)
        self.value_opt = torch.optim.Adam(self.value.parameters(), lr=cfg.lr_goal, fused=True)
        self.disc_opt = torch.optim.Adam(self.disc.parameters(), lr=cfg.disc_lr, fused=True)

    def v(self, net: nn.Module, o: Tensor, g: Tensor) -> Tensor:
        """``V(s, g)`` ``(B,)`` of ``net`` (the value network or its target)."""
        out: Tensor = net(torch.cat([self.obs_norm(o), self.goal_norm(g)], dim=-1)).squeeze(-1)
        return out

    def update_discriminator(self, b: Batch) -> dict[str, Tensor]:
        """One BCE + gradient-penalty step: positives ``(g, g)``, negatives ``(phi(s), g)``."""
        pos = self.disc.pairs(b.g, b.g)
        neg = self.disc.pairs(b.ag, b.g)
        bce = F.binary_cross_entropy_with_logits(
            self.disc(pos), torch.ones(pos.shape[0])
        ) + F.binary_cross_entropy_with_logits(self.disc(neg), torch.zeros(neg.shape[0]))
        u = torch.rand(pos.shape[0], 1, generator=self.generator)
        pen = gradient_penalty(self.disc, pos, neg, self.cfg.grad_penalty, u)
        loss = bce + pen
        self.disc_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.disc_opt.step()
        return {"loss/disc": bce.detach(), "loss/disc_gp": pen.detach()}

    def update(self, b: Batch) -> dict[str, Tensor]:
        """One step of the value function and the policy."""
        gamma = self.cfg.gamma
        with torch.no_grad():
            r = discriminator_reward(self.disc(self.disc.pairs(b.ag, b.g)))
            v_next = self.v(self.value_target, b.o2, b.g)
        v0 = self.v(self.value, b.o0, b.g)
        v = self.v(self.value, b.o, b.g)
        value_loss = gofar_value_loss(v0, v, v_next, r, gamma)
        w = gofar_weights(r, v_next, v.detach(), gamma)
        actor_loss = (w * ((self.actor(b.o, b.g) - b.u) ** 2).sum(-1)).mean()
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_opt.step()
        self.value_opt.zero_grad(set_to_none=True)
        value_loss.backward()
        self.value_opt.step()
        return {
            "loss/value": value_loss.detach(),
            "loss/actor": actor_loss.detach(),
            "weights/mean": w.mean(),
            "reward/disc_mean": r.mean(),
            "q/goal": v.detach().mean(),
        }

    def update_targets(self) -> None:
        """Polyak step of the value target."""
        polyak(self.value_target, self.value, self.cfg.polyak)

    def extra_state(self) -> dict[str, object]:
        """No state outside the networks and optimisers."""
        return {}

    def load_extra_state(self, state: dict[str, object]) -> None:
        """Nothing to restore."""

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """Optimisers by name (for checkpoints)."""
        return {"goal_actor": self.actor_opt, "value": self.value_opt, "disc": self.disc_opt}
