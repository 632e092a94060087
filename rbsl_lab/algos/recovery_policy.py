"""RbSL's recovery side, trained on D_rec with cost shaping: Q_r, Q_C (eq. 9) and pi_r (eq. 10).

One update on a relabelled D_rec batch:

1. Q_r: ``Q_r(s, a, g) -> r + gamma * Q_r'(s', pi_r'(s', g), g)`` plus the negative-action penalty
   on one action per state drawn from softmax(Q_r) over uniform candidates;
2. Q_C: ``Q_C(s, a, g) -> c + (1 - c) * gamma * Q_C'(s', pi_r'(s', g), g)`` (eq. 9);
3. pi_r: maximise ``Q_r(s, pi_r, g) - lambda * (Q_C(s, pi_r, g) - l')`` (eq. 10),

where ``l'`` is the run's ``q_c_limit``: the limit of ``cost_limit`` violations per episode on the
scale of the Q_C form in use (``qc_absorbing``; :func:`rbsl_lab.algos.cost_critic.constraint_limit`).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from rbsl_lab.algos.batch import Batch
from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.algos.cost_critic import cost_q_target
from rbsl_lab.algos.nets import Actor, Critic, Normalizer, frozen, polyak, target_copy
from rbsl_lab.algos.recovery import negative_action_penalty, recovery_policy_loss, sample_negative_actions


class RecoveryPolicy(nn.Module):
    """pi_r, its goal-reaching critic Q_r and the cost critic Q_C, with target networks.

    Args:
        cfg: The run config.
        obs_norm: Observation normaliser.
        goal_norm: Goal normaliser.
        generator: Torch generator for the negative actions.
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
        self.cfg, self.act_dim, self.generator = cfg, act_dim, generator
        self.limit = cfg.q_c_limit
        if not math.isfinite(self.limit):
            raise ValueError(f"q_c_limit must be resolved to a number (resolve_config does), got {self.limit}")
        self.actor = Actor(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        self.q_r = Critic(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        self.q_c = Critic(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        self.actor_target = target_copy(self.actor)
        self.q_r_target = target_copy(self.q_r)
        self.q_c_target = target_copy(self.q_c)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr_recovery, fused=True)
        self.q_r_opt = torch.optim.Adam(self.q_r.parameters(), lr=cfg.lr_recovery, fused=True)
        self.q_c_opt = torch.optim.Adam(self.q_c.parameters(), lr=cfg.lr_recovery, fused=True)

    def update(self, b: Batch) -> dict[str, Tensor]:
        """One step of Q_r, Q_C and pi_r; returns detached metrics."""
        cfg = self.cfg
        # one normalised input per batch for all six networks (they share the normalisers)
        x, x2 = self.actor.features(b.o, b.g), self.actor.features(b.o2, b.g)
        with torch.no_grad():
            a2 = self.actor_target.act(x2)
            y_r = torch.clamp(b.r + cfg.gamma * self.q_r_target.value(x2, a2), 0.0, 1.0 / (1.0 - cfg.gamma))
            y_c = cost_q_target(b.c, self.q_c_target.value(x2, a2), cfg.gamma, cfg.qc_absorbing)
        q_r = self.q_r.value(x, b.u)
        if cfg.neg_penalty == "none":  # the ablation: no candidates drawn, no penalty
            penalty = q_r.new_zeros(())
        else:
            a_neg = sample_negative_actions(self.q_r, b.o, b.g, cfg.neg_actions, self.act_dim, self.generator, x)
            penalty = negative_action_penalty(self.q_r.value(x, a_neg), cfg.neg_penalty)
        q_r_loss = ((q_r - y_r) ** 2).mean() + penalty
        self.q_r_opt.zero_grad(set_to_none=True)
        q_r_loss.backward()
        self.q_r_opt.step()

        q_c = self.q_c.value(x, b.u)
        q_c_loss = ((q_c - y_c) ** 2).mean()
        self.q_c_opt.zero_grad(set_to_none=True)
        q_c_loss.backward()
        self.q_c_opt.step()

        pi = self.actor.act(x)
        with frozen(self.q_r, self.q_c):
            q_r_pi, q_c_pi = self.q_r.value(x, pi), self.q_c.value(x, pi)
        pi_loss = recovery_policy_loss(q_r_pi, q_c_pi, cfg.lam, self.limit)
        self.actor_opt.zero_grad(set_to_none=True)
        pi_loss.backward()
        self.actor_opt.step()
        return {
            "loss/q_r": q_r_loss.detach(),
            "loss/q_c": q_c_loss.detach(),
            "loss/actor_r": pi_loss.detach(),
            "loss/neg_penalty": penalty.detach(),
            "q/recovery": q_r.detach().mean(),
            "q/cost": q_c.detach().mean(),
            "q/cost_pi_r": q_c_pi.detach().mean(),
        }

    def update_targets(self) -> None:
        """Polyak step of the three target networks."""
        for target, source in (
            (self.actor_target, self.actor),
            (self.q_r_target, self.q_r),
            (self.q_c_target, self.q_c),
        ):
            polyak(target, source, self.cfg.polyak)

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """Optimisers by name (for checkpoints)."""
        return {"recovery_actor": self.actor_opt, "q_r": self.q_r_opt, "q_c": self.q_c_opt}
