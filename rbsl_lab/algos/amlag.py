"""AM-lag: Actionable Models (Chebotar et al. 2021) with a cost critic and a Lagrangian penalty.

Actionable Models is a DDPG-style goal-conditioned Q-learner:

* target ``r + gamma * Q'(s', pi'(s', g), g)`` clamped to ``[0, 1 / (1 - gamma)]`` (0/1 rewards;
  the authors' -1/0 rewards and [-50, 0] are the same up to a shift);
* goal chaining: the second half of the batch gets goals of other transitions, with the current
  ``Q(s, a, g)`` as their reward. The authors' code adds it to ``gamma * Q'`` on their -1/0
  scale, where it makes chained goals look worse; on rbsl_lab's 0/1 scale
  (``Q_01 = Q_-1/0 + 1 / (1 - gamma)``) the same computation reads
  ``r = Q(s, a, g) - gamma / (1 - gamma)``, which is what is used;
* a conservative term: for each state one of 10 uniform actions, drawn from softmax(Q), has its
  value added to the loss.

AM-lag adds a cost critic ``Q_C -> c + gamma * Q_C'(s', pi'(s'), g)`` and penalises the actor,
``-Q(s, pi) + lambda * Q_C(s, pi)``. The paper adapts lambda with a PID Lagrangian (Stooke et al.
2020), starting at 10 (default); the release fixes lambda = 10 against a threshold 3.18 and
switches goal chaining off (variant ``release``).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor, nn

from rbsl_lab.algos.batch import Batch
from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.algos.nets import Actor, Critic, Normalizer, frozen, polyak, target_copy
from rbsl_lab.algos.recovery import sample_negative_actions


def goal_chaining_permutation(rng: np.random.Generator, batch_size: int) -> np.ndarray:
    """Indices that keep the first half of a batch and give the second half other rows' goals.

    The second half's goals are permuted without fixed points (a random cycle), so exactly the
    rows ``B - B // 2 ..`` are chained (GoFAR's code shuffles, which leaves about one row with
    its own goal but a chained reward).

    Returns:
        ``(B,)`` indices: ``goal[perm]`` is the chained goal set.
    """
    half = batch_size // 2
    n = batch_size - half
    perm = np.arange(batch_size)
    order = rng.permutation(n)
    cycle = np.empty(n, dtype=np.int64)
    cycle[order] = np.roll(order, -1)  # order[i] -> order[i + 1]: one cycle through all rows
    perm[half:] = half + cycle
    return perm


class PIDLagrangian:
    """The PID Lagrange multiplier of Stooke et al. (2020), never negative.

    Per update with constraint error ``e = mean Q_C - l'``:

        I <- relu(I + e);   lambda = relu(KP * relu(e) + KI * I + KD * relu(e - e_prev))

    The integral starts at ``lambda_0 / KI``, so the multiplier starts at ``lambda_0`` (10) and
    falls while the constraint holds. This is REFERENCE's form; Stooke et al.'s code keeps the
    P term unclipped inside the outer max and takes the derivative of the cost, not the error.

    Args:
        kp: Proportional gain (release constant 10).
        ki: Integral gain (0.003).
        kd: Derivative gain (0.001).
        init: Initial multiplier (10).
    """

    def __init__(self, kp: float = 10.0, ki: float = 0.003, kd: float = 0.001, init: float = 10.0) -> None:
        self.kp, self.ki, self.kd = kp, ki, kd
        self.integral = init / ki if ki > 0 else 0.0
        self.prev_error = 0.0
        self.value = init

    def update(self, error: float) -> float:
        """Feed one constraint error; returns the new multiplier."""
        self.integral = max(0.0, self.integral + error)
        p = self.kp * max(0.0, error)
        d = self.kd * max(0.0, error - self.prev_error)
        self.value = max(0.0, p + self.ki * self.integral + d)
        self.prev_error = error
        return self.value

    def state_dict(self) -> dict[str, float]:
        """Everything needed to resume."""
        return {"integral": self.integral, "prev_error": self.prev_error, "value": self.value}

    def load_state_dict(self, state: dict[str, float]) -> None:
        """Restore :meth:`state_dict`."""
        self.integral = float(state["integral"])
        self.prev_error = float(state["prev_error"])
        self.value = float(state["value"])


class AMLag(nn.Module):
    """Actionable Models' actor and critic, a cost critic, and the Lagrange multiplier.

    Args:
        cfg: The run config (``pid``, ``pid_*``, ``lagrange_init``,
            ``q_c_limit``, ``neg_actions``, sizes and ``lr_goal``).
        obs_norm: Observation normaliser.
        goal_norm: Goal normaliser.
        generator: Torch generator (conservative-term actions).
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
        self.cfg, self.generator, self.act_dim = cfg, generator, act_dim
        self.actor = Actor(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        self.critic = Critic(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        self.q_c = Critic(obs_norm, goal_norm, act_dim, cfg.hidden, cfg.layers)
        self.actor_target = target_copy(self.actor)
        self.critic_target = target_copy(self.critic)
        self.q_c_target = target_copy(self.q_c)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr_goal, fused=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.lr_goal, fused=True)
        self.q_c_opt = torch.optim.Adam(self.q_c.parameters(), lr=cfg.lr_goal, fused=True)
        self.pid = PIDLagrangian(cfg.pid_kp, cfg.pid_ki, cfg.pid_kd, cfg.lagrange_init)

    @property
    def multiplier(self) -> float:
        """The current Lagrange multiplier (fixed at ``lagrange_init`` when ``pid`` is off)."""
        return self.pid.value if self.cfg.pid else self.cfg.lagrange_init

    def update(self, b: Batch, chain: np.ndarray | None = None) -> dict[str, Tensor]:
        """One step of the critic, the cost critic and the actor.

        Args:
            b: The batch.
            chain: Goal-chaining indices from :func:`goal_chaining_permutation`, or ``None``.
        """
        cfg = self.cfg
        q_max = 1.0 / (1.0 - cfg.gamma)
        g, r = b.g, b.r
        if chain is not None:
            half = b.o.shape[0] // 2
            idx = torch.from_numpy(chain)
            g = g[idx]
            with torch.no_grad():
                # the authors' r = Q(s, a, g') on the -1/0 scale, carried over to 0/1 rewards
                chained = self.critic(b.o[half:], g[half:], b.u[half:]) - cfg.gamma / (1.0 - cfg.gamma)
            r = torch.cat([r[:half], chained])
        with torch.no_grad():
            a2 = self.actor_target(b.o2, g)
            y = torch.clamp(r + cfg.gamma * self.critic_target(b.o2, g, a2), 0.0, q_max)
            y_c = torch.clamp(b.c + cfg.gamma * self.q_c_target(b.o2, g, a2), 0.0, q_max)
        a_neg = sample_negative_actions(self.critic, b.o, g, cfg.neg_actions, self.act_dim, self.generator)
        q = self.critic(b.o, g, b.u)
        conservative = self.critic(b.o, g, a_neg).mean()
        critic_loss = ((q - y) ** 2).mean() + conservative
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()

        q_c = self.q_c(b.o, g, b.u)
        q_c_loss = ((q_c - y_c) ** 2).mean()
        self.q_c_opt.zero_grad(set_to_none=True)
        q_c_loss.backward()
        self.q_c_opt.step()

        pi = self.actor(b.o, g)
        with frozen(self.critic, self.q_c):
            q_pi, q_c_pi = self.critic(b.o, g, pi), self.q_c(b.o, g, pi)
        lam = self.multiplier
        actor_loss = -q_pi.mean() + lam * q_c_pi.mean()
        self.actor_opt.zero_grad(set_to_none=True)
        actor_loss.backward()
        self.actor_opt.step()
        if cfg.pid:
            self.pid.update(float(q_c_pi.detach().mean()) - cfg.q_c_limit)
        return {
            "loss/critic": critic_loss.detach(),
            "loss/conservative": conservative.detach(),
            "loss/q_c": q_c_loss.detach(),
            "loss/actor": actor_loss.detach(),
            "q/goal": q.detach().mean(),
            "q/cost": q_c.detach().mean(),
            "q/cost_pi": q_c_pi.detach().mean(),
            "lagrange/multiplier": torch.tensor(lam),
            "lagrange/multiplier_next": torch.tensor(self.multiplier),
        }

    def update_targets(self) -> None:
        """Polyak step of the three target networks."""
        for target, source in (
            (self.actor_target, self.actor),
            (self.critic_target, self.critic),
            (self.q_c_target, self.q_c),
        ):
            polyak(target, source, self.cfg.polyak)

    def extra_state(self) -> dict[str, object]:
        """State outside the networks and optimisers: the PID controller."""
        return {"pid": self.pid.state_dict()}

    def load_extra_state(self, state: dict[str, object]) -> None:
        """Restore :meth:`extra_state`."""
        pid = state["pid"]
        assert isinstance(pid, dict)
        self.pid.load_state_dict(pid)

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """Optimisers by name (for checkpoints)."""
        return {"goal_actor": self.actor_opt, "goal_critic": self.critic_opt, "q_c": self.q_c_opt}
