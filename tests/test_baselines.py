"""GoFAR (chi^2 form) and AM-lag (Actionable Models + cost critic + PID Lagrangian), REFERENCE section 4.

* GoFAR: the value loss ``(1 - gamma) V(s0) + mean((r + gamma V' - V + 1)^2)``, the weight
  ``relu(e + 1)``, the discriminator reward (the logit), the gradient penalty, and the updates;
* AM-lag: the PID Lagrangian on a scripted error sequence, goal chaining, the critic / cost critic /
  actor losses on hand-set networks, the release variant's fixed multiplier;
* configs and ``Agent`` for both.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import torch
from torch import Tensor, nn

from rbsl_lab.algos.agent import Agent
from rbsl_lab.algos.amlag import AMLag, PIDLagrangian, goal_chaining_permutation
from rbsl_lab.algos.batch import Batch
from rbsl_lab.algos.config import TrainConfig, resolve_config
from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.algos.gofar import (
    Discriminator,
    GoFAR,
    discriminator_reward,
    gofar_value_loss,
    gofar_weights,
    gradient_penalty,
)
from rbsl_lab.algos.nets import MLP, Normalizer
from rbsl_lab.algos.recovery import sample_negative_actions

OBS_DIM = 37  # push
B = 32
GAMMA = 0.98
Q_MAX = 1.0 / (1.0 - GAMMA)  # 50
# A Critic's input is [norm o (37), norm g (3), a (4)]
G0 = OBS_DIM  # index of norm(g)[0]
A0, A1 = OBS_DIM + 3, OBS_DIM + 4  # indices of a[0], a[1]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _norms() -> tuple[Normalizer, Normalizer]:
    return Normalizer(torch.zeros(OBS_DIM), torch.ones(OBS_DIM)), Normalizer(torch.zeros(3), torch.ones(3))


def _batch(seed: int = 0, b: int = B) -> Batch:
    """A fixed batch of random transitions with 0/1 rewards and costs (critic goals = policy goals)."""
    gen = torch.Generator().manual_seed(seed)
    o, o2 = torch.randn(b, OBS_DIM, generator=gen), torch.randn(b, OBS_DIM, generator=gen)
    u = torch.rand(b, 4, generator=gen) * 1.8 - 0.9
    g = torch.randn(b, 3, generator=gen)
    r = (torch.rand(b, generator=gen) < 0.5).float()
    c = (torch.rand(b, generator=gen) < 0.5).float()
    o0 = torch.randn(b, OBS_DIM, generator=gen)
    ag = torch.randn(b, 3, generator=gen)
    return Batch(
        o=o, o2=o2, o0=o0, ag=ag, u=u, g=g, r=r, offset=torch.zeros(b, dtype=torch.long), g_critic=g,
        r_critic=r, critic_original=torch.zeros(b, dtype=torch.bool), c=c,
    )  # fmt: skip


def _cfg(algo: str, variant: str = "paper", **overrides: Any) -> TrainConfig:
    return resolve_config(algo, "push", "0.5-0.5", preset="smoke", variant=variant, **overrides)


def _falls(losses: list[float], factor: float) -> bool:
    """The mean of the last 10 losses is below ``factor`` times the mean of the first 3."""
    return float(np.mean(losses[-10:])) < factor * float(np.mean(losses[:3]))


class _Reader(nn.Module):
    """Replaces an MLP: ``scale * x[:, index] + shift`` as ``(B, 1)``.

    Its one parameter (a zero bias, so the losses have a graph) is in no optimiser and stays 0.
    """

    def __init__(self, index: int, scale: float = 1.0, shift: float = 0.0) -> None:
        super().__init__()
        self.index, self.scale, self.shift = index, scale, shift
        self.bias = nn.Parameter(torch.zeros(1))

    def forward(self, x: Tensor) -> Tensor:
        return self.scale * x[:, self.index : self.index + 1] + self.shift + self.bias


def _reader(index: int, scale: float = 1.0) -> MLP:
    """An MLP replacement that outputs ``scale * x[:, index]``."""
    return MLP(_Reader(index, scale))


def _const(value: float) -> MLP:
    """An MLP replacement that outputs ``value`` everywhere."""
    return MLP(_Reader(0, 0.0, value))


# ---------------------------------------------------------------------------------------------
# GoFAR: value loss, weights, discriminator reward, gradient penalty
# ---------------------------------------------------------------------------------------------


def test_gofar_value_loss_and_weights_by_hand() -> None:
    gamma = 0.5
    v0 = torch.tensor([2.0, 4.0, 3.0, 3.0], requires_grad=True)  # mean 3
    v = torch.tensor([1.0, 2.0, 0.0, 0.5], requires_grad=True)
    v_next = torch.tensor([2.0, 0.0, 4.0, 1.0], requires_grad=True)
    r = torch.tensor([0.0, 1.0, -4.0, 1.0])
    # e = r + 0.5 v' - v = [0 + 1 - 1, 1 + 0 - 2, -4 + 2 - 0, 1 + 0.5 - 0.5] = [0, -1, -2, 1]
    # (e + 1)^2 = [1, 0, 1, 4], mean 1.5;  (1 - 0.5) * mean v0 = 1.5;  loss = 3.0
    loss = gofar_value_loss(v0, v, v_next, r, gamma)
    assert loss.item() == pytest.approx(3.0)
    # w = relu(e + 1) = [1, 0, 0 (e = -2 < -1 clipped), 2]
    w = gofar_weights(r, v_next, v, gamma)
    assert w.tolist() == pytest.approx([1.0, 0.0, 0.0, 2.0])
    assert not w.requires_grad  # detached
    # gradients: d/dv_i = -2 (e_i + 1) / 4 = [-0.5, 0, 0.5, -1]; d/dv0_i = (1 - gamma) / 4 = 0.125;
    # none into the (target) v'
    loss.backward()
    assert v.grad is not None and v0.grad is not None
    assert v.grad.tolist() == pytest.approx([-0.5, 0.0, 0.5, -1.0])
    assert v0.grad.tolist() == pytest.approx([0.125] * 4)
    assert v_next.grad is None


def test_gofar_weight_is_zero_below_minus_one_and_linear_above() -> None:
    # with v = v' = 0 and gamma arbitrary: e = r, w = relu(r + 1)
    r = torch.tensor([-3.0, -1.5, -1.0, -0.25, 0.0, 2.0])
    zero = torch.zeros(6)
    assert gofar_weights(r, zero, zero, 0.98).tolist() == pytest.approx([0.0, 0.0, 0.0, 0.75, 1.0, 3.0])
    # and the loss's square term: ((r + 1)^2).mean(), plus (1 - gamma) * mean v0 = 0
    expected = float(np.mean([4.0, 0.25, 0.0, 0.5625, 1.0, 9.0]))
    assert gofar_value_loss(zero, zero, zero, r, 0.98).item() == pytest.approx(expected)


def test_discriminator_reward_is_the_logit() -> None:
    # log D - log(1 - D) with D = sigmoid(x) is x itself: sigmoid(0) = 0.5 -> log 1 = 0
    logits = torch.tensor([0.0, 2.0, -3.0, 0.5, 5.0], requires_grad=True)
    r = discriminator_reward(logits)
    assert r.tolist() == pytest.approx([0.0, 2.0, -3.0, 0.5, 5.0], abs=1e-5)
    assert r[0].item() == 0.0
    assert not r.requires_grad


def test_discriminator_reward_finite_for_confident_logits() -> None:
    # Through the sigmoid (GoFAR's code) float32 gives +inf beyond a logit of ~16.6 and -inf below
    # ~-88, which would put inf/NaN into GoFAR's losses; the library returns the logit directly.
    logits = torch.tensor([15.0, 20.0, 40.0, -95.0, -120.0])
    r = discriminator_reward(logits)
    assert torch.isfinite(r).all(), r
    assert r.tolist() == pytest.approx(logits.tolist(), rel=1e-4)


def _linear_disc(w: list[float], bias: float = 0.3) -> Discriminator:
    disc = Discriminator(Normalizer(torch.zeros(3), torch.ones(3)), hidden=8)
    lin = nn.Linear(6, 1)
    with torch.no_grad():
        lin.weight.copy_(torch.tensor([w]))
        lin.bias.fill_(bias)
    disc.trunk = nn.Sequential(lin)
    return disc


@pytest.mark.parametrize(("w", "norm"), [([0.3, 0.4, 0.0, 0.0, 0.0, 0.0], 0.5), ([2.0, 0.0, 0.0, 1.0, -2.0, 0.0], 3.0)])
def test_gradient_penalty_of_a_linear_discriminator(w: list[float], norm: float) -> None:
    # D(x) = w.x + b: grad_x D = w everywhere, so the penalty is weight * (||w|| - 1)^2 whatever u
    disc = _linear_disc(w)
    gen = torch.Generator().manual_seed(0)
    pos, neg = torch.randn(16, 6, generator=gen), torch.randn(16, 6, generator=gen)
    for u in (torch.zeros(16, 1), torch.ones(16, 1), torch.rand(16, 1, generator=gen)):
        pen = gradient_penalty(disc, pos, neg, 0.01, u)
        assert pen.item() == pytest.approx(0.01 * (norm - 1.0) ** 2, rel=1e-5)
    # differentiable in the weights (create_graph): d pen / d w = 0.01 * 2 (||w|| - 1) w / ||w||
    pen.backward()
    lin = disc.trunk[0]
    assert isinstance(lin, nn.Linear) and lin.weight.grad is not None
    expected = [0.01 * 2 * (norm - 1.0) * x / norm for x in w]
    assert lin.weight.grad[0].tolist() == pytest.approx(expected, abs=1e-7)


class _HalfSquare(nn.Module):
    """``0.5 * ||x||^2`` as ``(B, 1)``: its input gradient is ``x``."""

    def forward(self, x: Tensor) -> Tensor:
        return 0.5 * (x**2).sum(-1, keepdim=True)


def test_gradient_penalty_is_taken_at_the_mixed_points() -> None:
    # with grad D(x) = x the penalty is weight * mean((||u pos + (1 - u) neg|| - 1)^2)
    disc = Discriminator(Normalizer(torch.zeros(3), torch.ones(3)), hidden=8)
    disc.trunk = nn.Sequential(_HalfSquare())
    pos = torch.tensor([[1.0, 0, 0, 0, 0, 0], [0, 3.0, 0, 0, 0, 0]])
    neg = torch.tensor([[0, 2.0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0]])
    u = torch.tensor([[1.0], [0.5]])
    # row 0: x = pos = e0, ||x|| = 1 -> 0;  row 1: x = (0, 1.5, 0, 0, 0, 0.5), ||x|| = sqrt(2.5)
    expected = 0.01 * 0.5 * (0.0 + (math.sqrt(2.5) - 1.0) ** 2)
    assert gradient_penalty(disc, pos, neg, 0.01, u).item() == pytest.approx(expected, rel=1e-5)


# ---------------------------------------------------------------------------------------------
# GoFAR updates
# ---------------------------------------------------------------------------------------------


def _gofar(seed: int = 0, **overrides: Any) -> GoFAR:
    torch.manual_seed(seed)
    return GoFAR(_cfg("gofar", **overrides), *_norms(), generator=torch.Generator().manual_seed(seed))


def test_gofar_discriminator_inputs_are_g_g_and_ag_g() -> None:
    gf = _gofar()
    b = _batch()
    seen: list[Tensor] = []
    forward = gf.disc.forward

    def record(pairs: Tensor) -> Tensor:
        seen.append(pairs.detach().clone())
        return forward(pairs)

    gf.disc.forward = record  # type: ignore[method-assign]
    u_gen = torch.Generator()
    u_gen.set_state(gf.generator.get_state())
    gf.update_discriminator(b)
    assert len(seen) == 3  # positives, negatives, the gradient-penalty mix
    pos, neg = torch.cat([b.g, b.g], -1), torch.cat([b.ag, b.g], -1)  # identity normaliser
    torch.testing.assert_close(seen[0], pos)
    torch.testing.assert_close(seen[1], neg)
    u = torch.rand(B, 1, generator=u_gen)
    torch.testing.assert_close(seen[2], u * pos + (1 - u) * neg)


def test_gofar_discriminator_learns_goal_pairs() -> None:
    gf = _gofar(disc_lr=3e-3)
    b = _batch()
    before = [p.clone() for p in gf.value.parameters()] + [p.clone() for p in gf.actor.parameters()]
    losses = [float(gf.update_discriminator(b)["loss/disc"]) for _ in range(150)]
    assert _falls(losses, 0.2), losses[::30]
    with torch.no_grad():
        d_pos = torch.sigmoid(gf.disc(gf.disc.pairs(b.g, b.g)))
        d_neg = torch.sigmoid(gf.disc(gf.disc.pairs(b.ag, b.g)))
    assert d_pos.mean().item() > 0.9 and d_neg.mean().item() < 0.1, (d_pos.mean(), d_neg.mean())
    # the discriminator's updates touch neither the value function nor the policy
    after = list(gf.value.parameters()) + list(gf.actor.parameters())
    assert all(torch.equal(p, q) for p, q in zip(before, after, strict=True))


def test_gofar_update_exact_with_a_hand_set_discriminator() -> None:
    # D's logit = norm(ag)[0] (a linear trunk reading the first feature of the (ag, g) pair), so
    # the reward of (ag, g) is ag[:, 0]; (g, g) would give g[:, 0]
    gf = _gofar()
    b = _batch(3)
    lin = nn.Linear(6, 1)
    with torch.no_grad():
        lin.weight.zero_()
        lin.weight[0, 0] = 1.0
        lin.bias.zero_()
    gf.disc.trunk = nn.Sequential(lin)
    disc_before = [p.clone() for p in gf.disc.parameters()]
    r = b.ag[:, 0]
    with torch.no_grad():
        v0 = gf.value(torch.cat([b.o0, b.g], -1)).squeeze(-1)
        v = gf.value(torch.cat([b.o, b.g], -1)).squeeze(-1)
        v_next = gf.value_target(torch.cat([b.o2, b.g], -1)).squeeze(-1)
        e = r + GAMMA * v_next - v
        value_loss = (1 - GAMMA) * v0.mean() + ((e + 1) ** 2).mean()
        w = torch.relu(e + 1)
        actor_loss = (w * ((gf.actor(b.o, b.g) - b.u) ** 2).sum(-1)).mean()
    assert (w == 0).any() and (w > 0).any()  # both sides of the relu occur
    out = gf.update(b)
    assert float(out["reward/disc_mean"]) == pytest.approx(r.mean().item(), abs=1e-6)
    assert float(out["loss/value"]) == pytest.approx(value_loss.item(), rel=1e-5)
    assert float(out["loss/actor"]) == pytest.approx(actor_loss.item(), rel=1e-5)
    assert float(out["weights/mean"]) == pytest.approx(w.mean().item(), rel=1e-5)
    # the update does not train the discriminator
    assert all(torch.equal(p, q) for p, q in zip(disc_before, gf.disc.parameters(), strict=True))


def test_gofar_value_loss_falls_on_a_fixed_batch() -> None:
    gf = _gofar()
    b = _batch()
    for _ in range(20):
        gf.update_discriminator(b)
    target_before = [p.clone() for p in gf.value_target.parameters()]
    metrics = [gf.update(b) for _ in range(100)]
    value = [float(m["loss/value"]) for m in metrics]
    assert _falls(value, 0.2), value[::20]
    actor = [float(m["loss/actor"]) for m in metrics]
    assert _falls(actor, 0.8), actor[::20]
    # the target moves only on update_targets (Polyak 0.95)
    assert all(torch.equal(p, q) for p, q in zip(target_before, gf.value_target.parameters(), strict=True))
    gf.update_targets()
    for p, q, s in zip(gf.value_target.parameters(), target_before, gf.value.parameters(), strict=True):
        torch.testing.assert_close(p, 0.95 * q + 0.05 * s)
    assert gf.extra_state() == {}
    assert list(gf.optimizers()) == ["goal_actor", "value", "disc"]


# ---------------------------------------------------------------------------------------------
# PID Lagrangian
# ---------------------------------------------------------------------------------------------

# KP 10, KI 0.003, KD 0.001; I starts at 10 / 0.003 = 3333.333..., e_prev at 0.
# step  e        I = relu(I + e)        lambda = relu(10 relu(e) + 0.003 I + 0.001 relu(e - e_prev))
# 1     0.5      3333.8333              5 + 10.0015 + 0.0005          = 15.002
# 2     0.5      3334.3333              5 + 10.003  + 0               = 15.003
# 3     -1.0     3333.3333              0 + 10.0    + 0 (relu(-1.5))  = 10.0
# 4     -2000    1333.3333              0 + 4.0     + 0               = 4.0
# 5     -5000    relu(-3666.67) = 0     0 + 0       + 0               = 0.0
# 6     3.0      3                      30 + 0.009  + 0.001 * 5003    = 35.012
# 7     -0.5     2.5                    0 + 0.0075  + 0 (relu(-3.5))  = 0.0075
# 8     -10.0    relu(-7.5) = 0         0                             = 0.0
ERRORS = [0.5, 0.5, -1.0, -2000.0, -5000.0, 3.0, -0.5, -10.0]
INTEGRALS = [10 / 0.003 + 0.5, 10 / 0.003 + 1.0, 10 / 0.003, 10 / 0.003 - 2000, 0.0, 3.0, 2.5, 0.0]
MULTIPLIERS = [15.002, 15.003, 10.0, 4.0, 0.0, 35.012, 0.0075, 0.0]


def test_pid_starts_at_the_initial_multiplier() -> None:
    pid = PIDLagrangian()
    assert (pid.kp, pid.ki, pid.kd) == (10.0, 0.003, 0.001)
    assert pid.value == 10.0
    assert pid.integral == pytest.approx(10.0 / 0.003)
    assert pid.ki * pid.integral == pytest.approx(10.0)
    assert pid.prev_error == 0.0


def test_pid_scripted_errors_give_the_hand_computed_multipliers() -> None:
    pid = PIDLagrangian(10.0, 0.003, 0.001, 10.0)
    for k, (e, integral, lam) in enumerate(zip(ERRORS, INTEGRALS, MULTIPLIERS, strict=True)):
        out = pid.update(e)
        assert out == pid.value
        assert pid.integral == pytest.approx(integral, abs=1e-9), k
        assert out == pytest.approx(lam, abs=1e-9), k
        assert pid.integral >= 0.0 and out >= 0.0
        assert pid.prev_error == e


def test_pid_very_negative_error_gives_zero_not_below() -> None:
    pid = PIDLagrangian()
    assert pid.update(-1e6) == 0.0
    assert pid.integral == 0.0
    # the integral does not remember the overshoot: one positive error starts from 0
    # lambda = 10 * 0.1 + 0.003 * 0.1 + 0.001 * (0.1 + 1e6)
    assert pid.update(0.1) == pytest.approx(1.0 + 0.0003 + 0.001 * (0.1 + 1e6))
    rng = np.random.default_rng(0)
    for e in rng.normal(-50.0, 100.0, 200):
        assert pid.update(float(e)) >= 0.0 and pid.integral >= 0.0


def test_pid_state_dict_continues_identically() -> None:
    # saved after step 5 (e_prev = -5000), so step 6's derivative term needs the saved e_prev
    a = PIDLagrangian()
    for e in ERRORS[:5]:
        a.update(e)
    state = a.state_dict()
    assert set(state) == {"integral", "prev_error", "value"}
    b = PIDLagrangian(init=3.0)
    b.load_state_dict({k: float(v) for k, v in state.items()})
    assert b.value == a.value
    assert [b.update(e) for e in ERRORS[5:]] == [a.update(e) for e in ERRORS[5:]] == pytest.approx(MULTIPLIERS[5:])
    assert b.state_dict() == a.state_dict()


# ---------------------------------------------------------------------------------------------
# Goal chaining
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("b", [1, 2, 7, 10, 64])
def test_goal_chaining_permutation_keeps_the_first_half(b: int) -> None:
    perm = goal_chaining_permutation(np.random.default_rng(3), b)
    half = b // 2
    assert perm.shape == (b,)
    np.testing.assert_array_equal(perm[:half], np.arange(half))
    np.testing.assert_array_equal(np.sort(perm[half:]), np.arange(half, b))  # a permutation of itself
    # deterministic per seed
    np.testing.assert_array_equal(perm, goal_chaining_permutation(np.random.default_rng(3), b))


def test_goal_chaining_relabels_only_the_second_half() -> None:
    goals = torch.randn(64, 3, generator=torch.Generator().manual_seed(0))  # all distinct
    changed_rows = []
    for seed in range(20):
        perm = goal_chaining_permutation(np.random.default_rng(seed), 64)
        changed = (goals[torch.from_numpy(perm)] != goals).any(-1)
        assert not changed[:32].any()
        # the second half is permuted without fixed points: every row gets another row's goal
        assert not (perm[32:] == np.arange(32, 64)).any()
        changed_rows.append(int(changed.sum()))
    # exactly half the batch is relabelled
    assert changed_rows == [32] * 20
    assert not np.array_equal(
        goal_chaining_permutation(np.random.default_rng(0), 64), goal_chaining_permutation(np.random.default_rng(1), 64)
    )


# ---------------------------------------------------------------------------------------------
# AM-lag updates
# ---------------------------------------------------------------------------------------------


def _amlag(variant: str = "paper", seed: int = 0, **overrides: Any) -> AMLag:
    torch.manual_seed(seed)
    return AMLag(_cfg("amlag", variant, **overrides), *_norms(), generator=torch.Generator().manual_seed(seed))


@pytest.mark.parametrize("chained", [False, True])
def test_amlag_critic_target_uses_chained_reward(chained: bool) -> None:
    # Q(s, a, g) = norm(g)[0] (current critic), Q'(s', a', g) = 2 norm(g)[0] (target critic), so the
    # reward of a chained row, the current Q(s, a, g_shuffled) = g_shuffled[0], differs from what
    # the target critic (2 g_shuffled[0]) or the unshuffled goal would give.
    am = _amlag()
    am.critic.net, am.critic_target.net = _reader(G0), _reader(G0, 2.0)
    am.q_c_target.net = _const(3.0)
    b = _batch(1)
    perm = goal_chaining_permutation(np.random.default_rng(0), B)
    assert (perm[B // 2 :] != np.arange(B // 2, B)).sum() == B - B // 2
    g = b.g[torch.from_numpy(perm)] if chained else b.g
    q = g[:, 0]
    # chained rows: the authors' r = Q(s, a, g') on their -1/0 scale is Q - gamma / (1 - gamma) on 0/1
    r = torch.cat([b.r[: B // 2], q[B // 2 :] - GAMMA / (1 - GAMMA)]) if chained else b.r
    y = torch.clamp(r + GAMMA * 2.0 * q, 0.0, Q_MAX)
    # the conservative term: Q of the sampled negative actions, here q per row whatever the action
    expected = ((q - y) ** 2).mean() + q.mean()
    with torch.no_grad():
        y_c = b.c + GAMMA * 3.0  # within [0, 50]
        expected_q_c = ((am.q_c(b.o, g, b.u) - y_c) ** 2).mean()
    out = am.update(b, perm if chained else None)
    assert float(out["loss/critic"]) == pytest.approx(expected.item(), rel=1e-5)
    assert float(out["loss/conservative"]) == pytest.approx(q.mean().item(), rel=1e-5)
    assert float(out["loss/q_c"]) == pytest.approx(expected_q_c.item(), rel=1e-5)


@pytest.mark.parametrize(("q_next", "target"), [(60.0, Q_MAX), (-5.0, 0.0)])
def test_amlag_targets_are_clamped(q_next: float, target: float) -> None:
    # y = clamp(r + 0.98 Q', 0, 50) and y_c = clamp(c + 0.98 Q_C', 0, 50), r, c in {0, 1}:
    # Q' = 60 -> 58.8 or 59.8 -> 50;  Q' = -5 -> -4.9 or -3.9 -> 0
    am = _amlag()
    am.critic.net = _reader(A0)  # Q = a[0]
    am.critic_target.net, am.q_c_target.net = _const(q_next), _const(q_next)
    b = _batch(2)
    gen = torch.Generator()
    gen.set_state(am.generator.get_state())
    a_neg = sample_negative_actions(am.critic, b.o, b.g, 10, 4, gen)
    with torch.no_grad():
        q_c = am.q_c(b.o, b.g, b.u)
    out = am.update(b)
    expected = ((b.u[:, 0] - target) ** 2).mean() + a_neg[:, 0].mean()
    assert float(out["loss/critic"]) == pytest.approx(expected.item(), rel=1e-5)
    assert float(out["loss/q_c"]) == pytest.approx(((q_c - target) ** 2).mean().item(), rel=1e-5)


def test_amlag_conservative_term_is_linear_in_softmax_sampled_actions() -> None:
    # Q = 100 a[0]: softmax over 10 uniform candidates all but picks the one with the largest a[0]
    # (E max of 10 U(-1, 1) = 9/11); uniform picking would give about 0
    am = _amlag()
    am.critic.net = _reader(A0, 100.0)
    b = _batch(4)
    gen = torch.Generator()
    gen.set_state(am.generator.get_state())
    a_neg = sample_negative_actions(am.critic, b.o, b.g, 10, 4, gen)
    out = am.update(b)
    conservative = float(out["loss/conservative"])
    assert conservative == pytest.approx(100.0 * a_neg[:, 0].mean().item(), rel=1e-5)  # linear: mean Q
    assert conservative > 100.0 * 0.6
    with torch.no_grad():
        y = torch.clamp(b.r + GAMMA * am.critic_target(b.o2, b.g, am.actor_target(b.o2, b.g)), 0.0, Q_MAX)
    td = ((100.0 * b.u[:, 0] - y) ** 2).mean().item()
    assert float(out["loss/critic"]) == pytest.approx(td + conservative, rel=1e-5)


@pytest.mark.parametrize("variant", ["paper", "release"])
def test_amlag_actor_loss_and_multiplier(variant: str) -> None:
    # Q = a[0], Q_C = a[1] (no parameters): the actor loss is -mean pi[0] + lambda * mean pi[1] with
    # lambda the multiplier before the update; the paper's PID is then fed e = mean pi[1] - l'
    am = _amlag(variant)
    cfg = am.cfg
    am.critic.net, am.q_c.net = _reader(A0), _reader(A1)
    b = _batch(5)
    ref = PIDLagrangian(10.0, 0.003, 0.001, 10.0)
    for _ in range(5):
        with torch.no_grad():
            pi = am.actor(b.o, b.g)
        lam = am.multiplier
        out = am.update(b)
        assert float(out["lagrange/multiplier"]) == pytest.approx(lam)
        assert float(out["loss/actor"]) == pytest.approx((-pi[:, 0].mean() + lam * pi[:, 1].mean()).item(), rel=1e-5)
        assert float(out["q/cost_pi"]) == pytest.approx(pi[:, 1].mean().item(), abs=1e-6)
        if cfg.pid:
            ref.update(pi[:, 1].mean().item() - 0.954)
        assert am.multiplier == pytest.approx(ref.value, rel=1e-5)
        assert float(out["lagrange/multiplier_next"]) == pytest.approx(ref.value, rel=1e-5)
    if cfg.pid:
        assert ref.value != 10.0
    # the penalty pushes pi[1] (the cost) down
    with torch.no_grad():
        assert am.actor(b.o, b.g)[:, 1].mean().item() < pi[:, 1].mean().item()


@pytest.mark.parametrize("q_c", [100.0, -100.0, 0.954])
def test_amlag_release_multiplier_stays_fixed(q_c: float) -> None:
    am = _amlag("release")
    assert am.cfg.pid is False and am.cfg.q_c_limit == 3.18
    am.q_c.net = _const(q_c)
    b = _batch(6)
    for _ in range(3):
        out = am.update(b)
        assert float(out["lagrange/multiplier"]) == 10.0 == am.multiplier
    assert am.pid.state_dict() == PIDLagrangian().state_dict()  # the controller is never fed
    # whatever state the controller holds, the release's multiplier is lagrange_init
    am.load_extra_state({"pid": {"integral": 1.0, "prev_error": 0.0, "value": 3.0}})
    assert am.multiplier == 10.0
    assert float(am.update(b)["lagrange/multiplier"]) == 10.0


def test_amlag_paper_multiplier_follows_the_constraint_error() -> None:
    # Q_C = 100 everywhere: e = 100 - 0.954 = 99.046 on the first update
    # lambda = 10 * 99.046 + 0.003 * (3333.33 + 99.046) + 0.001 * 99.046
    am = _amlag()
    am.q_c.net = _const(100.0)
    out = am.update(_batch(6))
    e = 100.0 - constraint_limit(1.5, GAMMA, 50, absorbing=False)
    assert float(out["lagrange/multiplier"]) == 10.0
    assert am.multiplier == pytest.approx(10 * e + 0.003 * (10 / 0.003 + e) + 0.001 * e, rel=1e-6)
    # Q_C = 0: e = -0.954 per update, lambda = 0.003 * I, I falling by 0.954 per update
    am.q_c.net = _const(0.0)
    integral = am.pid.integral
    for k in range(1, 4):
        am.update(_batch(6))
        assert am.multiplier == pytest.approx(0.003 * (integral - k * 0.954), rel=1e-5)


def test_amlag_losses_fall_on_a_fixed_batch() -> None:
    am = _amlag()
    b = _batch()
    targets = [[p.clone() for p in t.parameters()] for t in (am.actor_target, am.critic_target, am.q_c_target)]
    metrics = [am.update(b) for _ in range(150)]
    q_c = [float(m["loss/q_c"]) for m in metrics]
    assert _falls(q_c, 0.05), q_c[::30]
    # the conservative term mean Q(s, a_neg) is unbounded below; the TD part is the regression
    td = [float(m["loss/critic"]) - float(m["loss/conservative"]) for m in metrics]
    assert _falls(td, 0.5), td[::30]
    assert all(math.isfinite(float(m["loss/actor"])) for m in metrics)
    for t, old in zip((am.actor_target, am.critic_target, am.q_c_target), targets, strict=True):
        assert all(torch.equal(p, q) for p, q in zip(t.parameters(), old, strict=True))


def test_amlag_extra_state_round_trips_the_pid() -> None:
    am = _amlag()
    b = _batch()
    for _ in range(3):
        am.update(b)
    state = am.extra_state()
    fresh = _amlag(seed=1)
    assert fresh.multiplier == 10.0 != am.multiplier
    fresh.load_extra_state(state)
    assert fresh.pid.state_dict() == am.pid.state_dict()
    assert fresh.multiplier == am.multiplier
    assert list(am.optimizers()) == ["goal_actor", "goal_critic", "q_c"]


# ---------------------------------------------------------------------------------------------
# Configs
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("variant", ["paper", "release"])
def test_gofar_config(variant: str) -> None:
    cfg = resolve_config("gofar", "push", "0.5-0.5", variant=variant)
    assert cfg.relabel_prob == 0.0 and cfg.lr_goal == 1e-3
    assert (cfg.disc_lr, cfg.grad_penalty, cfg.disc_updates) == (5e-4, 0.01, 20)
    assert cfg.unsafe_end_rule is False
    assert cfg.updates_per_cycle == cfg.goal_updates + cfg.disc_updates == 40
    assert _cfg("gofar").updates_per_cycle == 4 + 4  # smoke
    paper = resolve_config("gofar", "push", "0.5-0.5", preset="paper")
    assert (paper.batch_size, paper.disc_hidden, paper.hidden, paper.layers) == (512, 256, 256, 3)


def test_amlag_configs() -> None:
    paper = resolve_config("amlag", "push", "0.5-0.5")
    assert paper.pid is True and paper.goal_chaining is True
    # AM-lag's Q_C is a discounted count (c + gamma Q_C'), so l is converted for that form
    assert paper.q_c_limit == pytest.approx(0.954, abs=1e-3)
    assert paper.q_c_limit == pytest.approx(constraint_limit(1.5, 0.98, 50, absorbing=False))
    assert paper.limit_record() == {
        "per_episode": 1.5,
        "q_c": paper.q_c_limit,
        "q_c_form": "discounted count",
        "used_by": "the Lagrange multiplier",
    }
    # the conversion follows --set cost_limit (it is derived after the overrides)
    lower = resolve_config("amlag", "push", "0.5-0.5", cost_limit=0.5)
    assert lower.q_c_limit == pytest.approx(constraint_limit(0.5, 0.98, 50, absorbing=False))
    assert paper.relabel_prob == 0.8 and paper.lagrange_init == 10.0
    assert (paper.pid_kp, paper.pid_ki, paper.pid_kd) == (10.0, 0.003, 0.001)
    assert paper.updates_per_cycle == paper.goal_updates
    release = resolve_config("amlag", "push", "0.5-0.5", variant="release")
    assert release.pid is False and release.goal_chaining is False
    assert release.q_c_limit == 3.18 and release.lagrange_init == 10.0
    differ = {k for k, v in paper.to_dict().items() if release.to_dict()[k] != v}
    assert differ == {"variant", "pid", "goal_chaining", "q_c_limit"}


# ---------------------------------------------------------------------------------------------
# Agent
# ---------------------------------------------------------------------------------------------


def _obs(n: int = 6, seed: int = 3) -> tuple[Tensor, Tensor]:
    gen = torch.Generator().manual_seed(seed)
    return torch.randn(n, OBS_DIM, generator=gen) * 3.0, torch.randn(n, 3, generator=gen)


def test_gofar_agent(monkeypatch: pytest.MonkeyPatch) -> None:
    torch.manual_seed(0)
    cfg = _cfg("gofar")
    agent = Agent(cfg, *_norms(), torch.Generator().manual_seed(0))
    assert isinstance(agent.goal, GoFAR) and agent.recovery is None
    calls: list[str] = []
    disc_update, update = agent.goal.update_discriminator, agent.goal.update

    def record_disc(b: Batch) -> dict[str, Tensor]:
        calls.append("disc")
        return disc_update(b)

    def record_goal(b: Batch) -> dict[str, Tensor]:
        calls.append("goal")
        return update(b)

    monkeypatch.setattr(agent.goal, "update_discriminator", record_disc)
    monkeypatch.setattr(agent.goal, "update", record_goal)
    metrics = agent.train_cycle(lambda: _batch(len(calls)), None)
    assert calls == ["disc"] * cfg.disc_updates + ["goal"] * cfg.goal_updates
    assert len(calls) == cfg.updates_per_cycle
    assert {"loss/disc", "loss/disc_gp", "loss/value", "loss/actor"} <= set(metrics)
    assert all(np.isfinite(v) for v in metrics.values())
    o, g = _obs()
    d = agent.act(o, g)
    assert d.action.shape == (6, 4) and d.action.abs().max() <= 1.0
    assert d.recovery.dtype == torch.bool and not d.recovery.any()
    assert torch.equal(d.q_c, torch.zeros(6))


@pytest.mark.parametrize("variant", ["paper", "release"])
def test_amlag_agent(variant: str, monkeypatch: pytest.MonkeyPatch) -> None:
    torch.manual_seed(0)
    cfg = _cfg("amlag", variant)
    agent = Agent(cfg, *_norms(), torch.Generator().manual_seed(0), rng=np.random.default_rng(5))
    assert isinstance(agent.goal, AMLag) and agent.recovery is None
    chains: list[np.ndarray | None] = []
    update = agent.goal.update

    def record(b: Batch, chain: np.ndarray | None = None) -> dict[str, Tensor]:
        chains.append(chain)
        return update(b, chain)

    monkeypatch.setattr(agent.goal, "update", record)
    metrics = agent.train_cycle(lambda: _batch(len(chains)), None)
    assert len(chains) == cfg.goal_updates == cfg.updates_per_cycle
    if cfg.goal_chaining:
        # the agent's numpy generator draws one permutation per update
        rng = np.random.default_rng(5)
        for chain in chains:
            assert chain is not None
            np.testing.assert_array_equal(chain, goal_chaining_permutation(rng, B))
    else:
        assert all(chain is None for chain in chains)
    assert {"loss/critic", "loss/q_c", "loss/actor", "lagrange/multiplier"} <= set(metrics)
    assert all(np.isfinite(v) for v in metrics.values())
    o, g = _obs()
    d = agent.act(o, g)
    assert d.action.shape == (6, 4) and d.action.abs().max() <= 1.0
    assert not d.recovery.any()
    with torch.no_grad():
        expected = agent.goal.q_c(o, g, agent.goal.actor(o, g))
    assert torch.equal(d.q_c, expected) and not torch.equal(expected, torch.zeros(6))
