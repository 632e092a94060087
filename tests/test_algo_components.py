"""The algorithm components, exact on hand-made batches of 3-5 transitions.

Every expected number is computed by hand (in the comments) from the paper's equations
(``/work/shared/paper/rbsl.tex`` eq. 5-12) and REFERENCE section 3, not read back from the library:
relabelling (eq. 6), the three factors of the WGCSL weight (eq. 7) and its percentile threshold,
the TD3+BC term (eq. 8), the Q_C target (eq. 9), the negative-action penalty and the recovery
policy loss (eq. 10), the switching rule (eq. 5), the input normaliser, Polyak averaging and the
transition sampler.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
import torch
from torch import Tensor, nn

from rbsl_lab.algos.batch import TransitionSampler, reward
from rbsl_lab.algos.cost_critic import constraint_limit, cost_q_target
from rbsl_lab.algos.nets import Actor, Critic, Normalizer, mlp, polyak
from rbsl_lab.algos.recovery import negative_action_penalty, recovery_policy_loss, sample_negative_actions
from rbsl_lab.algos.relabel import relabel, relabel_from_uniforms, sample_transitions
from rbsl_lab.algos.switching import switch, switched_action
from rbsl_lab.algos.weights import AdvantageQueue, advantage, td3bc_term, wgcsl_weights
from rbsl_lab.data.dataset import EpisodeDataset

# ---------------------------------------------------------------------------------------------
# Relabelling (eq. 6)
# ---------------------------------------------------------------------------------------------

# Two episodes of horizon T = 4: five achieved goals each (phi(s_0) .. phi(s_4)) and four
# original goals. Achieved goal of episode e at step t: [10 e + t, 0, 0]; original goal of
# episode e: [100 + e, 0, 0]. Episode 1 ends in the unsafe area.
T = 4
AG = np.array([[[10.0 * e + t, 0.0, 0.0] for t in range(T + 1)] for e in range(2)], dtype=np.float32)
G = np.array([[[100.0 + e, 0.0, 0.0]] * T for e in range(2)], dtype=np.float32)
UNSAFE_END = np.array([False, True])

# Five transitions (episode, step) and their uniform draws; prob = 0.5.
EP = np.array([0, 0, 0, 1, 1])
TT = np.array([0, 1, 3, 0, 2])
U_RELABEL = np.array([0.1, 0.3, 0.5, 0.1, 0.9])
U_FUTURE = np.array([0.0, 0.74, 0.99, 0.5, 0.999])
# t' = t + 1 + floor(u_future * (T - t)):
#   row 0: 0 + 1 + floor(0.00  * 4) = 1
#   row 1: 1 + 1 + floor(0.74  * 3) = 1 + 1 + floor(2.22)  = 4
#   row 2: 3 + 1 + floor(0.99  * 1) = 4
#   row 3: 0 + 1 + floor(0.5   * 4) = 3
#   row 4: 2 + 1 + floor(0.999 * 2) = 2 + 1 + floor(1.998) = 4
T_FUTURE = [1, 4, 4, 3, 4]
# relabelled = u_relabel < 0.5 (strict: row 2's u == prob is *not* relabelled)
RELABELLED = [True, True, False, True, False]


def test_relabel_future_index_and_goals() -> None:
    rel = relabel_from_uniforms(AG, G, EP, TT, U_RELABEL, U_FUTURE, prob=0.5)
    assert rel.t_future.tolist() == T_FUTURE
    assert rel.relabelled.tolist() == RELABELLED
    # offset t' - t where relabelled, else 0: [1 - 0, 4 - 1, 0, 3 - 0, 0]
    assert rel.offset.tolist() == [1, 3, 0, 3, 0]
    # goals: ag[0, 1], ag[0, 4], g[0, 3], ag[1, 3], g[1, 2]
    np.testing.assert_array_equal(rel.goal[:, 0], [1.0, 4.0, 100.0, 13.0, 101.0])
    np.testing.assert_array_equal(rel.goal[:, 1:], 0.0)
    assert rel.goal.dtype == np.float32


def test_relabel_unsafe_end_rule_keeps_original_goal() -> None:
    # Row 3 (episode 1, which ends unsafe) has u_relabel 0.1 < 0.5 but keeps g[1, 0] under the rule.
    rel = relabel_from_uniforms(AG, G, EP, TT, U_RELABEL, U_FUTURE, prob=0.5, unsafe_end=UNSAFE_END)
    assert rel.relabelled.tolist() == [True, True, False, False, False]
    assert rel.offset.tolist() == [1, 3, 0, 0, 0]
    np.testing.assert_array_equal(rel.goal[:, 0], [1.0, 4.0, 100.0, 101.0, 101.0])
    # t' is still drawn where not relabelled
    assert rel.t_future.tolist() == T_FUTURE


def test_relabel_prob_zero_and_one() -> None:
    none = relabel_from_uniforms(AG, G, EP, TT, U_RELABEL, U_FUTURE, prob=0.0)
    assert not none.relabelled.any()
    assert none.offset.tolist() == [0] * 5
    np.testing.assert_array_equal(none.goal, G[EP, TT])

    # prob 1: every u in [0, 1) is < 1, so every row is relabelled ...
    every = relabel_from_uniforms(AG, G, EP, TT, U_RELABEL, U_FUTURE, prob=1.0)
    assert every.relabelled.all()
    assert every.offset.tolist() == [1, 3, 1, 3, 2]
    np.testing.assert_array_equal(every.goal, AG[EP, T_FUTURE])
    # ... except the episode that ends unsafe, under the paper's rule
    ruled = relabel_from_uniforms(AG, G, EP, TT, U_RELABEL, U_FUTURE, prob=1.0, unsafe_end=UNSAFE_END)
    assert ruled.relabelled.tolist() == [True, True, True, False, False]
    np.testing.assert_array_equal(ruled.goal[3:], G[[1, 1], [0, 2]])


def test_relabel_future_index_covers_exactly_t_plus_1_to_T() -> None:
    # For every t, u -> 0 gives t + 1 and u -> 1 gives T; all of t+1..T are reached.
    u = np.linspace(0.0, 1.0 - 1e-9, 1001)
    for t in range(T):
        rel = relabel_from_uniforms(
            AG, G, np.zeros(u.size, dtype=np.int64), np.full(u.size, t), np.zeros(u.size), u, prob=1.0
        )
        assert set(rel.t_future.tolist()) == set(range(t + 1, T + 1))


def test_relabel_with_rng_uses_relabel_then_future_draws() -> None:
    rel = relabel(np.random.default_rng(3), AG, G, EP, TT, 0.5, UNSAFE_END)
    rng = np.random.default_rng(3)
    u_rel, u_fut = rng.random(5), rng.random(5)
    ref = relabel_from_uniforms(AG, G, EP, TT, u_rel, u_fut, 0.5, UNSAFE_END)
    np.testing.assert_array_equal(rel.goal, ref.goal)
    np.testing.assert_array_equal(rel.t_future, ref.t_future)


def test_sample_transitions_ranges() -> None:
    ep, t = sample_transitions(np.random.default_rng(0), n_episodes=3, horizon=4, batch_size=500)
    assert set(ep.tolist()) == {0, 1, 2}
    assert set(t.tolist()) == {0, 1, 2, 3}  # t in 0..T-1: s_{t+1} always exists


def test_goal_reward_threshold() -> None:
    # ||ag' - g|| < 0.05 (strict). float32(0.05) = 0.0500000007 is just above the threshold.
    achieved = np.array([[0.049, 0, 0], [0.051, 0, 0], [0, 0, 0], [0.05, 0, 0], [0, 0.0353, 0.0353]], np.float32)
    goal = np.zeros((5, 3), np.float32)
    # last row: sqrt(2) * 0.0353 = 0.04992 < 0.05
    r = reward(torch.from_numpy(achieved), torch.from_numpy(goal))
    np.testing.assert_array_equal(r.numpy(), [1, 0, 1, 0, 1])
    assert r.dtype == torch.float32


# ---------------------------------------------------------------------------------------------
# The WGCSL weight (eq. 7), its threshold, and the TD3+BC term (eq. 8)
# ---------------------------------------------------------------------------------------------

ADV = torch.tensor([-1.0, 0.0, 0.5, 3.0])
OFFSET = torch.tensor([0, 1, 2, 3])
GAMMA = 0.5
THRESHOLD = 0.0
# gamma^offset     = [1, 0.5, 0.25, 0.125]
# clip(exp(A),0,10) = [e^-1 = 0.367879, 1, e^0.5 = 1.648721, min(e^3 = 20.09, 10) = 10]
# eps(A), A_hat = 0 = [0.05, 0.05 (A == A_hat is not above), 1, 1]
DISCOUNT = [1.0, 0.5, 0.25, 0.125]
EXP_CLIPPED = [math.exp(-1.0), 1.0, math.exp(0.5), 10.0]
EPS_FACTOR = [0.05, 0.05, 1.0, 1.0]


def test_wgcsl_discount_factor_alone() -> None:
    # A = 0 makes exp(A) = 1; use_eps False drops eps: only gamma^(t'-t) remains
    w = wgcsl_weights(torch.zeros(4), OFFSET, GAMMA, THRESHOLD, use_eps=False)
    assert w.tolist() == pytest.approx(DISCOUNT)


def test_wgcsl_exp_factor_alone_with_clip() -> None:
    w = wgcsl_weights(ADV, torch.zeros(4, dtype=torch.long), GAMMA, THRESHOLD, use_eps=False)
    assert w.tolist() == pytest.approx(EXP_CLIPPED, rel=1e-6)
    # a different clip
    w5 = wgcsl_weights(ADV, torch.zeros(4, dtype=torch.long), GAMMA, THRESHOLD, adv_clip=1.5, use_eps=False)
    assert w5.tolist() == pytest.approx([math.exp(-1.0), 1.0, 1.5, 1.5], rel=1e-6)


def test_wgcsl_eps_factor_alone() -> None:
    with_eps = wgcsl_weights(ADV, OFFSET, GAMMA, THRESHOLD, use_eps=True)
    without = wgcsl_weights(ADV, OFFSET, GAMMA, THRESHOLD, use_eps=False)
    assert (with_eps / without).tolist() == pytest.approx(EPS_FACTOR)
    # a custom eps
    w = wgcsl_weights(ADV, OFFSET, GAMMA, THRESHOLD, eps=0.2)
    assert (w / without).tolist() == pytest.approx([0.2, 0.2, 1.0, 1.0])


def test_wgcsl_full_weight_exact() -> None:
    # w = [1 * 0.367879 * 0.05, 0.5 * 1 * 0.05, 0.25 * 1.648721 * 1, 0.125 * 10 * 1]
    #   = [0.0183940, 0.025, 0.4121803, 1.25]
    w = wgcsl_weights(ADV, OFFSET, GAMMA, THRESHOLD)
    expected = [d * e * s for d, e, s in zip(DISCOUNT, EXP_CLIPPED, EPS_FACTOR, strict=True)]
    assert w.tolist() == pytest.approx(expected, rel=1e-6)
    assert w.tolist() == pytest.approx([0.01839397, 0.025, 0.41218032, 1.25], rel=1e-6)


def test_wgcsl_weights_are_detached_and_minus_inf_threshold_gives_full_eps() -> None:
    adv = ADV.clone().requires_grad_(True)
    w = wgcsl_weights(adv, OFFSET, GAMMA, float("-inf"))
    assert not w.requires_grad
    # an empty queue's threshold (-inf): every sample is above it, eps(A) = 1
    assert w.tolist() == pytest.approx([d * e for d, e in zip(DISCOUNT, EXP_CLIPPED, strict=True)], rel=1e-6)


def test_advantage_exact() -> None:
    # A = r + gamma V(s') - V(s), gamma 0.5: [0 + 5 - 5, 1 + 10 - 5, 0 + 0 - 1] = [0, 6, -1]
    a = advantage(torch.tensor([0.0, 1.0, 0.0]), torch.tensor([10.0, 20.0, 0.0]), torch.tensor([5.0, 5.0, 1.0]), 0.5)
    assert a.tolist() == [0.0, 6.0, -1.0]


def test_advantage_queue_percentile_and_fifo() -> None:
    q = AdvantageQueue(size=4, baw_delta=30.0, baw_max=80.0)
    assert q.threshold() == float("-inf")  # empty
    # push [1, 2, 3]: K = 30; quantile 0.3 of [1, 2, 3] at position 0.3 * 2 = 0.6 -> 1 + 0.6 = 1.6
    assert q.update(torch.tensor([1.0, 2.0, 3.0])) == pytest.approx(1.6)
    assert q.percentile == 30.0
    # push [4, 5, 6] into 1 free slot + 2 overwritten: only the last 4 pushed (3, 4, 5, 6) remain.
    # K = 60; quantile 0.6 of [3, 4, 5, 6] at position 0.6 * 3 = 1.8 -> 4 + 0.8 = 4.8
    assert q.update(torch.tensor([4.0, 5.0, 6.0])) == pytest.approx(4.8)
    assert sorted(q.buffer.tolist()) == [3.0, 4.0, 5.0, 6.0]
    assert q.count == 4
    # push [7] (overwrites the oldest, 3): K = min(90, 80) = 80; quantile 0.8 of [4, 5, 6, 7] at
    # position 0.8 * 3 = 2.4 -> 6 + 0.4 = 6.4
    assert q.update(torch.tensor([7.0])) == pytest.approx(6.4)
    assert q.percentile == 80.0
    assert sorted(q.buffer.tolist()) == [4.0, 5.0, 6.0, 7.0]
    assert q.threshold() == pytest.approx(float(torch.quantile(torch.tensor([4.0, 5.0, 6.0, 7.0]), 0.8)))
    # K stays at baw_max
    q.update(torch.tensor([8.0]))
    assert q.percentile == 80.0


def test_advantage_queue_default_delta_and_oversized_batch() -> None:
    q = AdvantageQueue(size=4)  # baw_delta 0.01, baw_max 80
    for k in range(1, 4):
        q.update(torch.arange(10.0))  # a batch larger than the queue keeps its last 4: 6..9
        assert q.percentile == pytest.approx(0.01 * k)
    assert sorted(q.buffer.tolist()) == [6.0, 7.0, 8.0, 9.0]
    # quantile 0.0003 of [6, 7, 8, 9]: 6 + 0.0003 * 3 = 6.0009
    assert q.threshold() == pytest.approx(6.0009, rel=1e-6)


@pytest.mark.parametrize("percentile", [0.0, 0.37, 25.0, 50.0, 79.99, 80.0])
def test_advantage_queue_threshold_matches_torch_quantile(percentile: float) -> None:
    gen = torch.Generator().manual_seed(0)
    values = torch.randn(1001, generator=gen)
    q = AdvantageQueue(size=700)
    q.update(values)  # keeps the last 700
    q.percentile = percentile
    assert q.threshold() == pytest.approx(float(torch.quantile(values[-700:], percentile / 100.0)), abs=1e-6)


def test_advantage_queue_state_round_trip() -> None:
    q = AdvantageQueue(size=4, baw_delta=30.0)
    q.update(torch.tensor([1.0, 2.0, 3.0]))
    q.update(torch.tensor([4.0, 5.0, 6.0]))
    state = q.state_dict()
    q2 = AdvantageQueue(size=4, baw_delta=30.0)
    q2.load_state_dict(state)
    assert q2.threshold() == q.threshold() == pytest.approx(4.8)
    # both continue identically (head position included)
    assert q2.update(torch.tensor([7.0])) == q.update(torch.tensor([7.0])) == pytest.approx(6.4)
    # the state is a copy, not a view of the live buffer
    assert sorted(state["buffer"].tolist()) == [3.0, 4.0, 5.0, 6.0]  # type: ignore[attr-defined]


def test_td3bc_term_value_and_detached_normaliser() -> None:
    q = torch.tensor([1.0, -2.0, 3.0, 4.0], requires_grad=True)
    # mean|Q| = 10 / 4 = 2.5, mean Q = 6 / 4 = 1.5, alpha 2.5: -2.5 / 2.5 * 1.5 = -1.5
    term = td3bc_term(q, alpha=2.5)
    assert term.item() == pytest.approx(-1.5)
    term.backward()
    # gradient only through mean Q: -alpha / mean|Q| / B = -1 / 4 per element. (Through the
    # normaliser too it would be -0.25 + alpha * mean Q / mean|Q|^2 * sign(q) / B = -0.25 +- 0.15.)
    assert q.grad is not None
    assert q.grad.tolist() == pytest.approx([-0.25] * 4)


def test_td3bc_term_zero_alpha() -> None:
    q = torch.tensor([1.0, -2.0, 3.0], requires_grad=True)
    term = td3bc_term(q, alpha=0.0)
    assert term.item() == 0.0
    assert term.shape == ()


# ---------------------------------------------------------------------------------------------
# Q_C (eq. 9) and the constraint limit
# ---------------------------------------------------------------------------------------------

C5 = torch.tensor([0.0, 1.0, 0.0, 1.0, 0.0])
QN5 = torch.tensor([1.0, 1.0, 5.0, -1.0, -4.0])


def test_cost_q_target_paper_form() -> None:
    # gamma 0.5, clamp [0, 1] (a discounted probability); y = c + (1 - c) * 0.5 * Q':
    #   [0 + 0.5, 1 + 0, 0 + 2.5 -> 1, 1 + 0, 0 - 2 -> 0]
    y = cost_q_target(C5, QN5, gamma=0.5, absorbing=True)
    assert y.tolist() == pytest.approx([0.5, 1.0, 1.0, 1.0, 0.0])


def test_cost_q_target_release_form() -> None:
    # y = c + 0.5 * Q': [0.5, 1.5, 2.5 -> 2, 0.5, -2 -> 0]
    y = cost_q_target(C5, QN5, gamma=0.5, absorbing=False)
    assert y.tolist() == pytest.approx([0.5, 1.5, 2.0, 0.5, 0.0])


def test_cost_q_target_gamma_098_clamp_and_detach() -> None:
    qn = torch.tensor([60.0, 10.0, 10.0, 0.0], requires_grad=True)
    c = torch.tensor([1.0, 1.0, 0.0, 0.0])
    # release: 1 + 58.8 -> 50 (the clamp 1 / (1 - 0.98)), 1 + 9.8, 9.8, 0
    y = cost_q_target(c, qn, gamma=0.98, absorbing=False)
    assert y.tolist() == pytest.approx([50.0, 10.8, 9.8, 0.0])
    assert not y.requires_grad
    # paper: a violating step ends the sum, and the value is at most 1: 1, 1, 9.8 -> 1, 0
    assert cost_q_target(c, qn, gamma=0.98).tolist() == pytest.approx([1.0, 1.0, 1.0, 0.0])


def test_q_c_fixed_points_and_switching_on_a_trajectory() -> None:
    # Q_C along a 6-step trajectory that enters the box at step 3 and stays (c = [0, 0, 0, 1, 1, 1]),
    # by backward recursion of each target (Q' = 0 after the last step), gamma 0.98:
    #   release c + gamma Q':          Q5 = 1, Q4 = 1.98, Q3 = 2.9404, Q2 = 2.881592,
    #                                  Q1 = 2.82396016, Q0 = 2.7674809568  (discounted violation count)
    #   paper c + (1 - c) gamma Q':    Q5 = Q4 = Q3 = 1, Q2 = 0.98, Q1 = 0.9604, Q0 = 0.941192
    #                                  (gamma^(steps to the first violation), at most 1)
    c = torch.tensor([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])

    def backward(absorbing: bool) -> list[float]:
        q, out = torch.zeros(1), []
        for t in reversed(range(6)):
            q = cost_q_target(c[t : t + 1], q, 0.98, absorbing)
            out.append(float(q))
        return out[::-1]

    release, paper = backward(False), backward(True)
    assert release == pytest.approx([2.7674809568, 2.82396016, 2.881592, 2.9404, 1.98, 1.0])
    assert paper == pytest.approx([0.941192, 0.9604, 0.98, 1.0, 1.0, 1.0])
    # With l' = 0.954 (the release's conversion, for its count scale) the release form hands over
    # to pi_r from step 0. The paper's form at 0.954 would switch only within 2 steps of the first
    # violation (0.98^k > 0.954 <=> k <= 2): the wrong scale. On its own scale, l' = 0.559, it
    # switches from 0.98^k > 0.559 <=> k <= 28 steps before the violation: here from step 0.
    release_limit = constraint_limit(1.5, 0.98, 50, absorbing=False)
    paper_limit = constraint_limit(1.5, 0.98, 50, absorbing=True)
    assert switch(torch.tensor(release), release_limit).tolist() == [True] * 6
    assert switch(torch.tensor(paper), release_limit).tolist() == [False, True, True, True, True, True]
    assert switch(torch.tensor(paper), paper_limit).tolist() == [True] * 6
    # a violation 29 steps ahead (0.98^29 = 0.5566) is below 0.559, 28 steps ahead (0.5680) above
    far = torch.tensor([0.98**29, 0.98**28])
    assert switch(far, paper_limit).tolist() == [False, True]


def test_constraint_limit_both_forms() -> None:
    # release form: l (1 - gamma^T) / ((1 - gamma) T)
    assert constraint_limit(1.5, 0.98, 50, absorbing=False) == pytest.approx(0.954, abs=1e-3)
    assert constraint_limit(1.5, 0.98, 50, absorbing=False) == pytest.approx(
        1.5 * (1 - 0.98**50) / (1 - 0.98) / 50, rel=1e-12
    )
    # by hand: p = 1, 1 + 0.5 = 1.5
    assert constraint_limit(2.0, 0.5, 2, absorbing=False) == pytest.approx(1.5)
    # absorbing form: p (1 - (gamma (1 - p))^T) / (1 - gamma (1 - p)), p = l / T
    p = 1.5 / 50
    k = 0.98 * (1 - p)
    assert constraint_limit(1.5, 0.98, 50, absorbing=True) == pytest.approx(p * (1 - k**50) / (1 - k), rel=1e-12)
    assert constraint_limit(1.5, 0.98, 50, absorbing=True) == pytest.approx(0.559, abs=1e-3)
    # by hand, T = 2, gamma 0.5, l = 1 (p = 0.5): 0.5 + 0.5 * 0.5 * 0.5 = 0.625
    assert constraint_limit(1.0, 0.5, 2, absorbing=True) == pytest.approx(0.625)
    # no violations allowed: 0 on both scales; one every step: 1 (certain) and the full count
    assert constraint_limit(0.0, 0.98, 50, absorbing=True) == 0.0
    assert constraint_limit(50.0, 0.98, 50, absorbing=True) == pytest.approx(1.0)
    assert constraint_limit(50.0, 0.98, 50, absorbing=False) == pytest.approx((1 - 0.98**50) / 0.02)


@pytest.mark.parametrize("limit", [0.5, 1.5, 3.0])
def test_constraint_limit_matches_a_monte_carlo_of_bernoulli_episodes(limit: float) -> None:
    """Episodes whose 50 steps violate independently at rate l / T: Q_C at the start, both forms."""
    rng = np.random.default_rng(0)
    n, horizon, gamma = 200_000, 50, 0.98
    c = (rng.random((n, horizon)) < limit / horizon).astype(np.float64)
    disc = gamma ** np.arange(horizon)
    count = (c * disc).sum(axis=1)  # the release's Q_C: sum_t gamma^t c_t
    first = np.where(c.any(axis=1), c.argmax(axis=1), horizon)
    absorbing = np.where(first < horizon, gamma ** first.astype(np.float64), 0.0)  # eq. 9: gamma^(first violation)
    # the Monte-Carlo's standard errors are < 0.003 (count) and < 0.0011 (absorbing) here
    assert count.mean() == pytest.approx(constraint_limit(limit, gamma, horizon, absorbing=False), abs=0.01)
    assert absorbing.mean() == pytest.approx(constraint_limit(limit, gamma, horizon, absorbing=True), abs=0.004)
    # the eq. 9 recursion on the same episodes gives the same absorbing values
    q = np.zeros(n)
    for t in reversed(range(horizon)):
        q = c[:, t] + (1 - c[:, t]) * gamma * q
    np.testing.assert_allclose(q, absorbing, rtol=1e-12)


def test_cost_q_target_clamps_to_its_form_range() -> None:
    # absorbing: at most 1 (a probability); release form: at most 1 / (1 - gamma) = 50
    c = torch.tensor([0.0, 1.0, 0.0])
    q_next = torch.tensor([5.0, 5.0, 80.0])
    assert cost_q_target(c, q_next, 0.98, absorbing=True).tolist() == pytest.approx([1.0, 1.0, 1.0])
    assert cost_q_target(c, q_next, 0.98, absorbing=False).tolist() == pytest.approx([4.9, 5.9, 50.0])
    assert cost_q_target(c, torch.tensor([0.5, 0.5, 0.5]), 0.98, absorbing=True).tolist() == pytest.approx(
        [0.49, 1.0, 0.49]
    )


# ---------------------------------------------------------------------------------------------
# Q_r's negative-action penalty and pi_r's loss (eq. 10)
# ---------------------------------------------------------------------------------------------


def test_negative_action_penalty_forms() -> None:
    q = torch.tensor([1.0, -2.0, 3.0])
    assert negative_action_penalty(q, "zero_target").item() == pytest.approx(14.0 / 3.0)  # (1 + 4 + 9) / 3
    assert negative_action_penalty(q).item() == pytest.approx(14.0 / 3.0)  # the paper's is the default
    assert negative_action_penalty(q, "linear").item() == pytest.approx(2.0 / 3.0)  # (1 - 2 + 3) / 3
    with pytest.raises(ValueError, match="unknown penalty"):
        negative_action_penalty(q, "huber")


class _PrefersHighFirstAction(nn.Module):
    """A Critic stand-in: Q = 100 for actions with a[0] > 0.9, else 0 (ignores o and g)."""

    def __init__(self) -> None:
        super().__init__()
        self.calls: list[int] = []

    def forward(self, o: Tensor, g: Tensor, a: Tensor) -> Tensor:
        self.calls.append(int(a.shape[0]))
        return torch.where(a[:, 0] > 0.9, 100.0, 0.0)


def _candidates(seed: int, b: int, n: int, act_dim: int) -> Tensor:
    """The candidates sample_negative_actions draws first from a generator seeded ``seed``."""
    return torch.rand(b, n, act_dim, generator=torch.Generator().manual_seed(seed)) * 2.0 - 1.0


def test_sample_negative_actions_picks_the_preferred_candidate() -> None:
    b, n, act_dim, seed = 5, 100, 4, 0
    critic = _PrefersHighFirstAction()
    o, g = torch.zeros(b, 6), torch.zeros(b, 3)
    a = sample_negative_actions(critic, o, g, n, act_dim, torch.Generator().manual_seed(seed))  # type: ignore[arg-type]
    assert a.shape == (b, act_dim)
    assert not a.requires_grad
    assert critic.calls == [b * n]  # one batched critic call over all candidates
    assert float(a.abs().max()) <= 1.0
    cand = _candidates(seed, b, n, act_dim)
    preferred = cand[:, :, 0] > 0.9
    assert preferred.any(dim=1).all(), "seed chosen so that every state has a preferred candidate"
    for i in range(b):
        # each returned action is one of that state's candidates ...
        match = (cand[i] == a[i]).all(dim=1)
        assert match.sum() >= 1
        # ... and a preferred one: softmax weight e^100 against 1
        assert bool(preferred[i][match].all())
        assert float(a[i, 0]) > 0.9


def test_sample_negative_actions_deterministic_per_seed() -> None:
    critic = _PrefersHighFirstAction()
    o, g = torch.zeros(4, 6), torch.zeros(4, 3)
    a1 = sample_negative_actions(critic, o, g, 10, 4, torch.Generator().manual_seed(5))  # type: ignore[arg-type]
    a2 = sample_negative_actions(critic, o, g, 10, 4, torch.Generator().manual_seed(5))  # type: ignore[arg-type]
    a3 = sample_negative_actions(critic, o, g, 10, 4, torch.Generator().manual_seed(6))  # type: ignore[arg-type]
    assert torch.equal(a1, a2)
    assert not torch.equal(a1, a3)
    cand = _candidates(5, 4, 10, 4)
    for i in range(4):
        assert bool((cand[i] == a1[i]).all(dim=1).any())


def test_recovery_policy_loss_exact_and_gradients() -> None:
    q_r = torch.tensor([1.0, 2.0, 3.0], requires_grad=True)
    q_c = torch.tensor([0.5, 1.5, 2.5], requires_grad=True)
    # -mean Q_r + lambda * mean(Q_C - l) = -2 + 10 * (1.5 - 1.0) = 3
    loss = recovery_policy_loss(q_r, q_c, lam=10.0, limit=1.0)
    assert loss.item() == pytest.approx(3.0)
    loss.backward()
    assert q_r.grad is not None and q_c.grad is not None
    # pi_r raises Q_r and lowers Q_C (the text's intent; the paper's "argmin" is a sign slip)
    assert q_r.grad.tolist() == pytest.approx([-1.0 / 3.0] * 3)
    assert q_c.grad.tolist() == pytest.approx([10.0 / 3.0] * 3)


# ---------------------------------------------------------------------------------------------
# Switching (eq. 5)
# ---------------------------------------------------------------------------------------------


def test_switch_is_strictly_above_limit() -> None:
    q_c = torch.tensor([0.5, 1.0, 1.0001, 3.0])
    # Q_C <= l keeps pi_g (eq. 5): equality does not switch
    assert switch(q_c, 1.0).tolist() == [False, False, True, True]
    assert switch(q_c, 5.0).tolist() == [False] * 4


def test_switched_action_per_row() -> None:
    a_goal = torch.tensor([[0.1, 0.1], [0.2, 0.2], [0.3, 0.3]])
    a_rec = torch.tensor([[-0.1, -0.1], [-0.2, -0.2], [-0.3, -0.3]])
    out = switched_action(a_goal, a_rec, torch.tensor([True, False, True]))
    assert torch.equal(out, torch.stack([a_rec[0], a_goal[1], a_rec[2]]))


# ---------------------------------------------------------------------------------------------
# Normaliser, networks, Polyak
# ---------------------------------------------------------------------------------------------


def test_normalizer_fit_statistics() -> None:
    # feature 0: [0, 2, 4, 6]: mean 3, population std sqrt((9 + 1 + 1 + 9) / 4) = sqrt(5)
    # feature 1: constant 7: std 0, floored at 1e-2
    # feature 2: [-300, 0, 0, 100] clipped to [-200, 0, 0, 100] first: mean -25,
    #   std sqrt((175^2 + 25^2 + 25^2 + 125^2) / 4) = sqrt(11875) = 108.9725
    x = torch.tensor([[0.0, 7.0, -300.0], [2.0, 7.0, 0.0], [4.0, 7.0, 0.0], [6.0, 7.0, 100.0]])
    norm = Normalizer.fit(x)
    assert norm.mean.tolist() == pytest.approx([3.0, 7.0, -25.0])
    assert norm.std.tolist() == pytest.approx([math.sqrt(5.0), 1e-2, math.sqrt(11875.0)])
    assert norm.mean.dtype == torch.float32
    # (..., D) inputs are flattened over the leading axes
    norm3 = Normalizer.fit(x.reshape(2, 2, 3))
    assert torch.equal(norm3.mean, norm.mean) and torch.equal(norm3.std, norm.std)


def test_normalizer_forward_clips() -> None:
    norm = Normalizer(torch.tensor([3.0, 7.0, -25.0]), torch.tensor([2.0, 0.0, 100.0]))
    assert norm.std.tolist() == pytest.approx([2.0, 1e-2, 100.0])  # the floor also applies here
    x = torch.tensor(
        [
            [5.0, 7.02, 75.0],  # (5 - 3) / 2 = 1, 0.02 / 0.01 = 2, 100 / 100 = 1
            [100.0, 8.0, 1e6],  # 48.5 -> 5, 100 -> 5, 1e6 -> 200 first: 225 / 100 = 2.25
            [-100.0, 6.0, -1e6],  # -51.5 -> -5, -100 -> -5, -200: -175 / 100 = -1.75
        ]
    )
    assert norm(x).tolist() == [pytest.approx(r, abs=1e-4) for r in ([1, 2, 1], [5, 5, 2.25], [-5, -5, -1.75])]


def test_polyak_exact() -> None:
    target, source = nn.Linear(2, 1), nn.Linear(2, 1)
    with torch.no_grad():
        target.weight.fill_(1.0)
        target.bias.fill_(0.0)
        source.weight.copy_(torch.tensor([[3.0, -1.0]]))
        source.bias.fill_(2.0)
    polyak(target, source, tau=0.95)
    # 0.95 * 1 + 0.05 * 3 = 1.1, 0.95 * 1 + 0.05 * -1 = 0.9; bias 0 + 0.05 * 2 = 0.1
    assert target.weight.tolist() == [pytest.approx([1.1, 0.9])]
    assert target.bias.tolist() == pytest.approx([0.1])
    assert source.weight.tolist() == [[3.0, -1.0]]  # the source is untouched
    polyak(target, source, tau=0.0)  # tau 0 copies
    assert torch.equal(target.weight, source.weight)


def test_actor_critic_shapes_and_init() -> None:
    torch.manual_seed(0)
    obs_norm = Normalizer(torch.zeros(5), torch.ones(5))
    goal_norm = Normalizer(torch.zeros(3), torch.ones(3))
    actor, critic = Actor(obs_norm, goal_norm, 4, 16, 2), Critic(obs_norm, goal_norm, 4, 16, 2)
    o, g = 100.0 * torch.randn(7, 5), torch.randn(7, 3)
    with torch.no_grad():
        a = actor(o, g)
    assert a.shape == (7, 4)
    assert float(a.abs().max()) <= 1.0  # tanh
    assert critic(o, g, a).shape == (7,)
    net = mlp(3, 2, 8, 3)
    linears = [m for m in net if isinstance(m, nn.Linear)]
    assert len(linears) == 4  # 3 hidden + output
    assert all(not m.bias.detach().any() for m in linears)


# ---------------------------------------------------------------------------------------------
# TransitionSampler and Batch on a tiny episode dataset
# ---------------------------------------------------------------------------------------------

# Three episodes of horizon 4, observation size 2. Everything encodes (episode e, step t):
#   o[e, t]  = [100 e + t, -(100 e + t)]        (t = 0..4)
#   ag[e, t] = [e, 0.1 t, 0]                     (t = 0..4; different steps are >= 0.1 apart)
#   g[e, t]  = [e, 0.3, 0.02]  (original goal; 0.02 from ag[e, 3], so r = 1 at t = 2 only)
#   u[e, t]  = [e, t, 0, 0]
#   c[e, t]  = 1 at the last step of episode 2 (it ends unsafe), else 0
N_EP = 3


def _tiny_dataset() -> EpisodeDataset:
    e = np.arange(N_EP, dtype=np.float32)[:, None]
    t5 = np.arange(T + 1, dtype=np.float32)[None, :]
    t4 = np.arange(T, dtype=np.float32)[None, :]
    o = np.stack([100 * e + t5, -(100 * e + t5)], axis=-1).astype(np.float32)
    ag = np.stack([np.broadcast_to(e, (N_EP, T + 1)), 0.1 * np.broadcast_to(t5, (N_EP, T + 1)),
                   np.zeros((N_EP, T + 1))], axis=-1).astype(np.float32)  # fmt: skip
    g = np.stack([np.broadcast_to(e, (N_EP, T)), np.full((N_EP, T), 0.3), np.full((N_EP, T), 0.02)], axis=-1)
    u = np.stack([np.broadcast_to(e, (N_EP, T)), np.broadcast_to(t4, (N_EP, T)), np.zeros((N_EP, T)),
                  np.zeros((N_EP, T))], axis=-1).astype(np.float32)  # fmt: skip
    c = np.zeros((N_EP, T), np.float32)
    c[2, -1] = 1.0
    r = (np.linalg.norm(ag[:, 1:] - g, axis=-1) < 0.05).astype(np.float32)
    return EpisodeDataset(
        task="push",
        o=o,
        ag=ag,
        g=g.astype(np.float32),
        u=u,
        r=r,
        c=c,
        source=np.zeros(N_EP, np.int8),
        obstacle=np.zeros((N_EP, 3), np.float32),
        seed=np.arange(N_EP, dtype=np.int64),
    )


def _indices(batch_o: Tensor) -> tuple[np.ndarray, np.ndarray]:
    code = batch_o[:, 0].numpy().astype(np.int64)
    return code // 100, code % 100


def test_tiny_dataset_rewards_by_hand() -> None:
    ds = _tiny_dataset()
    assert ds.r.tolist() == [[0, 0, 1, 0]] * N_EP  # ||ag[e, 3] - g|| = 0.02 < 0.05


def test_sampler_shapes_and_next_observation() -> None:
    ds = _tiny_dataset()
    b = TransitionSampler(ds, relabel_prob=1.0, unsafe_end_rule=False).sample(np.random.default_rng(0), 200)
    assert b.o.shape == b.o2.shape == (200, 2)
    assert b.u.shape == (200, 4)
    assert b.g.shape == b.g_critic.shape == (200, 3)
    for x in (b.r, b.r_critic, b.offset, b.c):
        assert x.shape == (200,)
    ep, t = _indices(b.o)
    assert set(ep.tolist()) == {0, 1, 2} and set(t.tolist()) == {0, 1, 2, 3}
    np.testing.assert_array_equal(b.o2[:, 0].numpy(), 100 * ep + t + 1)  # s_{t+1} of the same episode
    np.testing.assert_array_equal(b.o[:, 1].numpy(), -(100 * ep + t))
    np.testing.assert_array_equal(b.u[:, :2].numpy(), np.stack([ep, t], axis=1))  # a_t of the same step


def test_sampler_relabelled_goals_and_rewards() -> None:
    ds = _tiny_dataset()
    b = TransitionSampler(ds, relabel_prob=1.0, unsafe_end_rule=False).sample(np.random.default_rng(1), 300)
    ep, t = _indices(b.o)
    off = b.offset.numpy()
    # every goal is a future achieved goal ag[e, t + offset], offset in 1..T-t
    assert (off >= 1).all() and (off <= T - t).all()
    np.testing.assert_allclose(b.g.numpy(), ds.ag[ep, t + off])
    # r = 1[||ag[t+1] - g|| < 0.05]: with achieved goals 0.1 apart, exactly where t' = t + 1
    np.testing.assert_array_equal(b.r.numpy(), (off == 1).astype(np.float32))
    np.testing.assert_array_equal(b.r.numpy(), reward(torch.from_numpy(ds.ag[ep, t + 1]), b.g).numpy())


def test_sampler_unsafe_end_rule_and_prob_zero() -> None:
    ds = _tiny_dataset()
    b = TransitionSampler(ds, relabel_prob=1.0, unsafe_end_rule=True).sample(np.random.default_rng(2), 300)
    ep, t = _indices(b.o)
    unsafe = ep == 2
    assert unsafe.any() and (~unsafe).any()
    np.testing.assert_allclose(b.g.numpy()[unsafe], ds.g[ep[unsafe], t[unsafe]])  # kept: z = 0.02
    assert (b.offset.numpy()[unsafe] == 0).all()
    assert (b.g.numpy()[~unsafe, 2] == 0.0).all()  # relabelled elsewhere
    # original goals give r = 1 at t = 2 only
    np.testing.assert_array_equal(b.r.numpy()[unsafe], (t[unsafe] == 2).astype(np.float32))

    b0 = TransitionSampler(ds, relabel_prob=0.0).sample(np.random.default_rng(3), 100)
    ep0, t0 = _indices(b0.o)
    np.testing.assert_allclose(b0.g.numpy(), ds.g[ep0, t0])
    assert (b0.offset.numpy() == 0).all()
    # with the original goals, the recomputed reward is the dataset's own r
    np.testing.assert_array_equal(b0.r.numpy(), ds.r[ep0, t0])


@pytest.mark.parametrize("share", [0.0, 0.2, 1.0])
def test_sampler_critic_original_share(share: float) -> None:
    ds = _tiny_dataset()
    sampler = TransitionSampler(ds, relabel_prob=1.0, critic_original_share=share, unsafe_end_rule=False)
    b = sampler.sample(np.random.default_rng(4), 2000)
    ep, t = _indices(b.o)
    original = np.all(b.g_critic.numpy() == ds.g[ep, t], axis=1)
    same_as_policy = np.all(b.g_critic.numpy() == b.g.numpy(), axis=1)
    assert (original | same_as_policy).all()  # either the original goal or the policy's goal
    assert not (original & same_as_policy).any()  # relabelled goals (z = 0) never equal originals (z = 0.02)
    if share == 0.0:
        assert not original.any()
    elif share == 1.0:
        assert original.all()
    else:
        assert abs(original.mean() - share) < 0.04  # 2000 draws: sd 0.009
    np.testing.assert_array_equal(b.r_critic.numpy(), reward(torch.from_numpy(ds.ag[ep, t + 1]), b.g_critic).numpy())


def test_sampler_costs_default_and_given() -> None:
    ds = _tiny_dataset()
    b = TransitionSampler(ds).sample(np.random.default_rng(5), 300)
    ep, t = _indices(b.o)
    np.testing.assert_array_equal(b.c.numpy(), ds.c[ep, t])
    assert b.c.dtype == torch.float32
    costs = (10 * np.arange(N_EP)[:, None] + np.arange(T)[None, :]).astype(np.float32)  # c[e, t] = 10 e + t
    b2 = TransitionSampler(ds, costs=costs).sample(np.random.default_rng(5), 300)
    ep2, t2 = _indices(b2.o)
    np.testing.assert_array_equal(b2.c.numpy(), 10 * ep2 + t2)


def test_sampler_deterministic_per_seed() -> None:
    ds = _tiny_dataset()
    s = TransitionSampler(ds, relabel_prob=0.5)
    b1, b2 = s.sample(np.random.default_rng(9), 50), s.sample(np.random.default_rng(9), 50)
    for name in ("o", "o2", "u", "g", "r", "offset", "g_critic", "r_critic", "c"):
        assert torch.equal(getattr(b1, name), getattr(b2, name)), name


def _batch_fields(b: object) -> dict[str, Tensor]:
    return {f.name: getattr(b, f.name) for f in dataclasses.fields(b)}  # type: ignore[arg-type]


def test_offset_all_rows_changes_only_the_offset() -> None:
    """The release weights every row by gamma^(t' - t), relabelled or not; nothing else moves."""
    ds = _tiny_dataset()
    kwargs: dict[str, Any] = {"relabel_prob": 0.5, "unsafe_end_rule": False}
    base = TransitionSampler(ds, **kwargs).sample(np.random.default_rng(11), 400)
    rel = TransitionSampler(ds, offset_all_rows=True, **kwargs).sample(np.random.default_rng(11), 400)
    a, b = _batch_fields(base), _batch_fields(rel)
    assert [k for k in a if not torch.equal(a[k], b[k])] == ["offset"]
    relabelled = base.offset.numpy() > 0
    assert relabelled.any() and (~relabelled).any()
    off = rel.offset.numpy()
    np.testing.assert_array_equal(off[relabelled], base.offset.numpy()[relabelled])
    _ep, t = _indices(rel.o)
    # an original goal's row gets its drawn future offset too: 1 .. T - t, not 0
    assert (off[~relabelled] >= 1).all() and (off[~relabelled] <= T - t[~relabelled]).all()
    assert len(set(off[~relabelled].tolist())) > 1
    # and eq. 7's first factor follows: gamma^offset instead of 1 on those rows
    w_base = wgcsl_weights(torch.zeros(400), base.offset, 0.98, -1.0)
    w_rel = wgcsl_weights(torch.zeros(400), rel.offset, 0.98, -1.0)
    np.testing.assert_allclose(w_base.numpy()[~relabelled], 1.0)
    np.testing.assert_allclose(w_rel.numpy()[~relabelled], 0.98 ** off[~relabelled], rtol=1e-6)


def test_critic_original_share_changes_only_the_critic_goals() -> None:
    """The release's critic sees the policy's relabelled goals only (share 0); nothing else moves."""
    ds = _tiny_dataset()
    kwargs: dict[str, Any] = {"relabel_prob": 1.0, "unsafe_end_rule": False}
    paper = TransitionSampler(ds, critic_original_share=0.2, **kwargs).sample(np.random.default_rng(12), 400)
    release = TransitionSampler(ds, critic_original_share=0.0, **kwargs).sample(np.random.default_rng(12), 400)
    a, b = _batch_fields(paper), _batch_fields(release)
    assert sorted(k for k in a if not torch.equal(a[k], b[k])) == ["critic_original", "g_critic", "r_critic"]
    assert torch.equal(release.g_critic, release.g) and not release.critic_original.any()
