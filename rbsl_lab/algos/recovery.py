"""The recovery side: the goal-reaching critic Q_r with the negative-action penalty, and pi_r (eq. 10).

Q_r is trained on D_rec like any goal-reaching critic, plus a penalty on out-of-distribution
actions (paper section IV-C): for every state, ``N`` uniform actions are drawn (release: 10),
one is picked from ``softmax(Q_r(s, a_k, g))`` and its target is set to 0 (paper:
``penalty="zero_target"``, a squared error towards 0) or its value is added to the loss
(release: ``penalty="linear"``).

The recovery policy maximises ``Q_r(s, pi_r, g) - lambda * (Q_C(s, pi_r, g) - l)`` (eq. 10; the
paper writes argmin of the same expression, a sign slip: the text says pi_r reduces Q_C), with
lambda fixed (10 in the release).
"""

from __future__ import annotations

import torch
from torch import Tensor

from rbsl_lab.algos.nets import Critic


def sample_negative_actions(
    critic: Critic,
    o: Tensor,
    g: Tensor,
    n_actions: int,
    act_dim: int,
    generator: torch.Generator,
    features: Tensor | None = None,
) -> Tensor:
    """One negative action per state, drawn from softmax(Q_r) over ``n_actions`` uniform actions.

    Args:
        critic: Q_r.
        o: Observations ``(B, D)``.
        g: Goals ``(B, 3)``.
        n_actions: Candidates per state (10).
        act_dim: Action size.
        generator: Torch generator (for determinism).
        features: ``critic.features(o, g)`` ``(B, D + 3)`` if the caller has it already (the
            same floats: each state is normalised once, then repeated for its candidates).

    Returns:
        Actions ``(B, act_dim)`` in [-1, 1], detached.
    """
    b = o.shape[0]
    cand = torch.rand(b, n_actions, act_dim, generator=generator) * 2.0 - 1.0
    with torch.no_grad():
        flat = cand.reshape(b * n_actions, act_dim)
        if features is None:
            q = critic(o.repeat_interleave(n_actions, 0), g.repeat_interleave(n_actions, 0), flat)
        else:
            q = critic.value(features.repeat_interleave(n_actions, 0), flat)
        q = q.reshape(b, n_actions)
        pick = torch.multinomial(torch.softmax(q, dim=1), 1, generator=generator).squeeze(1)
    return cand[torch.arange(b), pick]


def negative_action_penalty(q_neg: Tensor, penalty: str = "zero_target") -> Tensor:
    """The OOD penalty on ``Q_r(s, a_neg, g)`` ``(B,)``: ``mean(q^2)`` (paper), ``mean(q)`` (release), 0 (``none``)."""
    if penalty == "none":
        return q_neg.new_zeros(())
    if penalty == "zero_target":
        return (q_neg**2).mean()
    if penalty == "linear":
        return q_neg.mean()
    raise ValueError(f"unknown penalty {penalty!r}; valid: zero_target, linear, none")


def recovery_policy_loss(q_r: Tensor, q_c: Tensor, lam: float, limit: float) -> Tensor:
    """Eq. 10 as a loss: ``-mean Q_r(s, pi_r) + lambda * mean(Q_C(s, pi_r) - l)``, both ``(B,)``."""
    loss: Tensor = -q_r.mean() + lam * (q_c - limit).mean()
    return loss
