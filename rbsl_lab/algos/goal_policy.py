"""The goal-conditioned side: GCSL, WGCSL (eq. 7) and RbSL's pi_g (WGCSL + TD3+BC term, eq. 8).

One update on a relabelled batch (eq. 6):

* critic (WGCSL, RbSL): ``Q(s, a, g_c) -> r + gamma * Q'(s', pi'(s', g_c), g_c)``, the target
  clamped to ``[0, 1 / (1 - gamma)]`` (0/1 rewards; the release's -1/0 rewards and [-50, 0]
  clamp are the same up to a shift);
* policy: ``mean(w * ||pi(s, g') - a||^2) - alpha / mean|Q| * mean Q(s, pi(s, g'), g')`` with
  ``w = 1`` (GCSL) or the weight of eq. 7 (WGCSL, RbSL); the advantage uses
  ``V(s) = Q(s, pi(s, g'), g')`` and the target networks for ``V(s')``.

The deterministic policy's squared error is the log-likelihood of a fixed-variance Gaussian.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from rbsl_lab.algos.batch import Batch
from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.algos.nets import Actor, Critic, Normalizer, frozen, polyak, target_copy
from rbsl_lab.algos.weights import AdvantageQueue, advantage, td3bc_term, wgcsl_weights


class GoalPolicy(nn.Module):
    """pi_g with, unless the algorithm is GCSL, its critic Q_g and target networks.

    Args:
        cfg: The run config (``algo``, sizes, learning rates, weight settings).
        obs_norm: Observation normaliser.
        goal_norm: Goal normaliser.
        act_dim: Action size.
    """

    def __init__(self, cfg: TrainConfig, obs_norm: Normalizer, goal_norm: Normalizer, act_dim: int = 4) -> None:
        super().__init__()
        self.cfg = cfg
        self.uses_critic = cfg.algo != "gcsl"
        self.alpha = cfg.alpha if cfg.algo == "rbsl" else 0.0
        self.actor = Actor(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr_goal, fused=True)
        if self.uses_critic:
            self.critic = Critic(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
            self.actor_target = target_copy(self.actor)
            self.critic_target = target_copy(self.critic)
            self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.lr_goal, fused=True)
            self.queue = AdvantageQueue(cfg.queue_size, cfg.baw_delta, cfg.baw_max)

    def update(self, b: Batch) -> dict[str, Tensor]:
        """One gradient step of the critic, then the actor; returns detached metrics."""
        if not self.uses_critic:
            loss = ((self.actor(b.o, b.g) - b.u) ** 2).sum(-1).mean()
            self.actor_opt.zero_grad(set_to_none=True)
            loss.backward()
            self.actor_opt.step()
            return {"loss/actor": loss.detach()}
        cfg = self.cfg
        q_max = 1.0 / (1.0 - cfg.gamma)
        # one normalised input per (states, goals) pair for all four networks (shared normalisers)
        x, x2 = self.actor.features(b.o, b.g), self.actor.features(b.o2, b.g)
        with torch.no_grad():
            # V'(s', g) serves the advantage and, where the critic's goal is g too, its target;
            # only the rows with an original goal need a second target pass.
            v_next = self.critic_target.value(x2, self.actor_target.act(x2))
            q_next = v_next.clone()
            rows = torch.nonzero(b.critic_original).squeeze(1)
            if rows.numel():
                x2c = self.actor.features(b.o2[rows], b.g_critic[rows])
                q_next[rows] = self.critic_target.value(x2c, self.actor_target.act(x2c))
            y = torch.clamp(b.r_critic + cfg.gamma * q_next, 0.0, q_max)
        q = self.critic.value(self.actor.features(b.o, b.g_critic), b.u)
        critic_loss = ((q - y) ** 2).mean()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        pi = self.actor.act(x)
        with frozen(self.critic):
            q_pi = self.critic.value(x, pi)
        adv = advantage(b.r, v_next, q_pi.detach(), cfg.gamma)
        threshold = self.queue.update(adv)
        w = wgcsl_weights(adv, b.offset, cfg.gamma, threshold, cfg.adv_clip, cfg.eps, cfg.use_eps)
        bc = (w * ((pi - b.u) ** 2).sum(-1)).mean()
        actor_loss = bc + td3bc_term(q_pi, self.alpha)
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_opt.step()
        return {
            "loss/critic": critic_loss.detach(),
            "loss/actor": actor_loss.detach(),
            "loss/bc": bc.detach(),
            "q/goal": q.detach().mean(),
            "weights/mean": w.mean(),
            "weights/full_share": (adv > threshold).float().mean(),
            "adv/mean": adv.mean(),
            "adv/threshold": torch.tensor(threshold if threshold != float("-inf") else 0.0),
        }

    def update_targets(self) -> None:
        """Polyak step of the target networks (no-op for GCSL)."""
        if self.uses_critic:
            polyak(self.actor_target, self.actor, self.cfg.polyak)
            polyak(self.critic_target, self.critic, self.cfg.polyak)

    def extra_state(self) -> dict[str, object]:
        """State outside the networks and optimisers: the advantage queue."""
        return {"queue": self.queue.state_dict()} if self.uses_critic else {}

    def load_extra_state(self, state: dict[str, object]) -> None:
        """Restore :meth:`extra_state`."""
        if self.uses_critic:
            queue = state["queue"]
            assert isinstance(queue, dict)
            self.queue.load_state_dict(queue)

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """Optimisers by name (for checkpoints)."""
        opts: dict[str, torch.optim.Optimizer] = {"goal_actor": self.actor_opt}
        if self.uses_critic:
            opts["goal_critic"] = self.critic_opt
        return opts
