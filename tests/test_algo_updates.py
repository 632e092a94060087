"""Updates, acting, configs and checkpoints of GCSL, WGCSL and RbSL.

* repeated updates on one fixed batch make each algorithm's loss fall (the target networks are
  not moved, so every regression has a fixed target);
* ``Agent.act`` follows the switching rule (eq. 5) with a hand-set Q_C;
* ``resolve_config`` builds the paper and release variants (REFERENCE section 3's table of the
  release's per-task alpha and relabelling probability) and rejects bad input;
* an agent's checkpoint round-trips through ``rbsl_lab.runs`` with ``weights_only=True``.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from torch import Tensor, nn

from rbsl_lab.algos.agent import Agent
from rbsl_lab.algos.batch import Batch
from rbsl_lab.algos.config import TrainConfig, release_alpha, release_relabel_prob, resolve_config
from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.algos.goal_policy import GoalPolicy
from rbsl_lab.algos.nets import MLP, Normalizer
from rbsl_lab.algos.recovery_policy import RecoveryPolicy
from rbsl_lab.errors import InvalidOptionError, RbslError
from rbsl_lab.runs import RunDirError, load_checkpoint, save_checkpoint

OBS_DIM = 37  # push
B = 32


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _norms() -> tuple[Normalizer, Normalizer]:
    return Normalizer(torch.zeros(OBS_DIM), torch.ones(OBS_DIM)), Normalizer(torch.zeros(3), torch.ones(3))


def _batch(seed: int = 0, b: int = B, original_share: float = 0.0) -> Batch:
    """A fixed batch of random transitions, with 0/1 rewards and costs.

    A share of the critic's goals are other ("original") goals, flagged in ``critic_original``;
    elsewhere ``g_critic`` is ``g``, as the sampler makes them.
    """
    gen = torch.Generator().manual_seed(seed)
    o, o2 = torch.randn(b, OBS_DIM, generator=gen), torch.randn(b, OBS_DIM, generator=gen)
    u = torch.rand(b, 4, generator=gen) * 1.8 - 0.9
    g = torch.randn(b, 3, generator=gen)
    r = (torch.rand(b, generator=gen) < 0.5).float()
    c = (torch.rand(b, generator=gen) < 0.5).float()
    offset = torch.randint(0, 6, (b,), generator=gen)
    original = torch.rand(b, generator=gen) < original_share
    g_critic = torch.where(original[:, None], torch.randn(b, 3, generator=gen), g)
    r_critic = torch.where(original, (torch.rand(b, generator=gen) < 0.5).float(), r)
    o0 = torch.randn(b, OBS_DIM, generator=gen)
    ag = torch.randn(b, 3, generator=gen)
    return Batch(
        o=o, o2=o2, o0=o0, ag=ag, u=u, g=g, r=r, offset=offset, g_critic=g_critic, r_critic=r_critic,
        critic_original=original, c=c,
    )  # fmt: skip


def _cfg(algo: str, variant: str = "paper", **overrides: Any) -> TrainConfig:
    return resolve_config(algo, "push", "0.5-0.5", preset="smoke", variant=variant, **overrides)


def _falls(losses: list[float], factor: float) -> bool:
    """The mean of the last 10 losses is below ``factor`` times the mean of the first 3."""
    return float(np.mean(losses[-10:])) < factor * float(np.mean(losses[:3]))


# ---------------------------------------------------------------------------------------------
# Losses fall on one fixed batch
# ---------------------------------------------------------------------------------------------


def test_gcsl_actor_loss_falls_and_has_no_critic() -> None:
    torch.manual_seed(0)
    gp = GoalPolicy(_cfg("gcsl"), *_norms())
    assert not gp.uses_critic
    assert not hasattr(gp, "critic") and not hasattr(gp, "queue") and not hasattr(gp, "critic_target")
    assert list(gp.optimizers()) == ["goal_actor"]
    b = _batch()
    # the loss is plain behaviour cloning: mean over the batch of ||pi(s, g) - a||^2
    with torch.no_grad():
        expected_first = ((gp.actor(b.o, b.g) - b.u) ** 2).sum(-1).mean().item()
    losses = [float(gp.update(b)["loss/actor"]) for _ in range(150)]
    assert losses[0] == pytest.approx(expected_first, rel=1e-6)
    assert _falls(losses, 0.2), losses[::30]
    before = copy.deepcopy(gp.actor.state_dict())
    gp.update_targets()  # no-op without a critic
    assert all(torch.equal(v, gp.actor.state_dict()[k]) for k, v in before.items())


@pytest.mark.parametrize("variant", ["paper", "release"])
def test_wgcsl_critic_loss_falls(variant: str) -> None:
    torch.manual_seed(0)
    cfg = _cfg("wgcsl", variant)
    gp = GoalPolicy(cfg, *_norms())
    assert gp.uses_critic and gp.alpha == 0.0  # no TD3+BC term for WGCSL, whatever cfg.alpha says
    b = _batch()
    metrics = [gp.update(b) for _ in range(150)]
    critic = [float(m["loss/critic"]) for m in metrics]
    assert _falls(critic, 0.05), critic[::30]
    actor = [float(m["loss/actor"]) for m in metrics]
    assert _falls(actor, 0.5), actor[::30]
    # the advantage queue saw every batch and K rose by baw_delta (0.01 for push) per update
    assert gp.queue.count == min(150 * B, cfg.queue_size) == 2_000  # smoke queue: 2,000
    assert gp.queue.percentile == pytest.approx(150 * 0.01)


@pytest.mark.parametrize("share", [0.0, 0.3, 1.0])
def test_goal_critic_loss_exact_on_first_update(share: float) -> None:
    # critic target y = clamp(r_c + gamma * Q'(s', pi'(s', g_c), g_c), 0, 1 / (1 - gamma)) with the
    # critic's goals g_c (the original goal on a share of rows), computed here row by row
    torch.manual_seed(0)
    cfg = _cfg("wgcsl")
    gp = GoalPolicy(cfg, *_norms())
    b = _batch(7, original_share=share)
    if share == 0.3:
        assert 0 < int(b.critic_original.sum()) < B
    with torch.no_grad():
        # make the target critic's values large enough for the clamp to matter
        last = gp.critic_target.net[-1]
        assert isinstance(last, nn.Linear)
        last.bias.fill_(2.0)
        q_next = torch.stack(
            [gp.critic_target(b.o2[i : i + 1], b.g_critic[i : i + 1],
                              gp.actor_target(b.o2[i : i + 1], b.g_critic[i : i + 1]))[0] for i in range(B)]
        )  # fmt: skip
        y = torch.clamp(b.r_critic + 0.98 * q_next, 0.0, 50.0)
        expected = ((gp.critic(b.o, b.g_critic, b.u) - y) ** 2).mean().item()
    assert float(gp.update(b)["loss/critic"]) == pytest.approx(expected, rel=1e-5)


def test_rbsl_goal_side_uses_alpha_and_loss_falls() -> None:
    torch.manual_seed(0)
    cfg = _cfg("rbsl", "release")
    gp = GoalPolicy(cfg, *_norms())
    assert gp.alpha == cfg.alpha == 1.0  # release alpha for push at expert share 0.5
    b = _batch()
    critic = [float(gp.update(b)["loss/critic"]) for _ in range(150)]
    assert _falls(critic, 0.05), critic[::30]


@pytest.mark.parametrize("variant", ["paper", "release"])
def test_rbsl_recovery_q_losses_fall(variant: str) -> None:
    torch.manual_seed(0)
    cfg = _cfg("rbsl", variant)
    rp = RecoveryPolicy(cfg, *_norms(), generator=torch.Generator().manual_seed(0))
    b = _batch()
    metrics = [rp.update(b) for _ in range(150)]
    q_c = [float(m["loss/q_c"]) for m in metrics]
    q_r = [float(m["loss/q_r"]) for m in metrics]
    assert _falls(q_c, 0.05), q_c[::30]
    # q_r's loss = TD error + the penalty on fresh negative actions at every step
    penalties = [float(m["loss/neg_penalty"]) for m in metrics]
    td = [loss - pen for loss, pen in zip(q_r, penalties, strict=True)]
    assert _falls(td, 0.6), td[::30]
    if variant == "paper":
        # mean(Q^2) >= 0: the whole loss falls, more slowly than its TD part
        assert min(penalties) >= 0.0
        assert _falls(q_r, 0.6), q_r[::30]
    else:
        # the release's linear mean(Q) is unbounded below: it pushes Q_r of the sampled actions
        # negative (below the [0, 50] range of its own targets), so the total loss even turns
        # negative; only its TD part is a meaningful "falls" check
        assert penalties[-1] < penalties[0]


def test_recovery_limit_is_on_the_scale_of_its_q_c_form() -> None:
    rp = RecoveryPolicy(_cfg("rbsl"), *_norms(), generator=torch.Generator())
    assert rp.limit == rp.cfg.q_c_limit == pytest.approx(constraint_limit(1.5, 0.98, 50, absorbing=True))
    assert rp.limit == pytest.approx(0.559, abs=1e-3)
    count = RecoveryPolicy(_cfg("rbsl", qc_absorbing=False), *_norms(), generator=torch.Generator())
    assert count.limit == pytest.approx(constraint_limit(1.5, 0.98, 50, absorbing=False))
    assert count.limit == pytest.approx(0.954, abs=1e-3)


class _FirstActionValue(nn.Module):
    """Replaces a Critic's MLP: Q = a[0] + bias (the action is the last 4 inputs), bias = 0."""

    def __init__(self, scale: float = 1.0) -> None:
        super().__init__()
        self.scale = scale
        self.bias = nn.Parameter(torch.zeros(1))  # not in the critic's optimiser: stays 0

    def forward(self, x: Tensor) -> Tensor:
        out: Tensor = self.scale * x[:, -4:-3] + self.bias
        return out


def test_recovery_actor_step_lowers_q_c() -> None:
    # With Q_r = 0 and Q_C(s, a, g) = a[0] frozen (the replacement nets are in no optimiser),
    # eq. 10's loss is lambda * mean(pi_r[0] - l'): pi_r must learn to push a[0] down towards -1.
    torch.manual_seed(0)
    rp = RecoveryPolicy(_cfg("rbsl"), *_norms(), generator=torch.Generator().manual_seed(0))
    rp.q_c.net, rp.q_c_target.net = MLP(_FirstActionValue()), MLP(_FirstActionValue())
    rp.q_r.net, rp.q_r_target.net = MLP(_FirstActionValue(0.0)), MLP(_FirstActionValue(0.0))
    b = _batch()
    with torch.no_grad():
        start = rp.actor(b.o, b.g)[:, 0].mean().item()
    for _ in range(50):
        out = rp.update(b)
    with torch.no_grad():
        end = rp.actor(b.o, b.g)[:, 0]
    assert end.mean().item() < start - 0.5
    assert end.mean().item() < -0.8
    # the reported actor loss is -0 + 10 * (mean a[0] - l') of the policy before the step
    assert float(out["loss/actor_r"]) == pytest.approx(10 * (float(out["q/cost_pi_r"]) - rp.limit), rel=1e-5)


def test_updates_leave_targets_until_polyak() -> None:
    torch.manual_seed(0)
    agent = Agent(_cfg("rbsl"), *_norms(), torch.Generator().manual_seed(0))
    assert agent.recovery is not None
    assert isinstance(agent.goal, GoalPolicy)
    pairs = [
        (agent.goal.actor_target, agent.goal.actor),
        (agent.goal.critic_target, agent.goal.critic),
        (agent.recovery.actor_target, agent.recovery.actor),
        (agent.recovery.q_r_target, agent.recovery.q_r),
        (agent.recovery.q_c_target, agent.recovery.q_c),
    ]
    before = [[p.clone() for p in t.parameters()] for t, _ in pairs]
    b = _batch()
    agent.goal.update(b)
    agent.recovery.update(b)
    for (target, source), old in zip(pairs, before, strict=True):
        assert all(torch.equal(p, q) for p, q in zip(target.parameters(), old, strict=True))
        assert not all(torch.equal(p, q) for p, q in zip(source.parameters(), old, strict=True))
    agent.goal.update_targets()
    agent.recovery.update_targets()
    for (target, source), old in zip(pairs, before, strict=True):
        for p, q, s in zip(target.parameters(), old, source.parameters(), strict=True):
            torch.testing.assert_close(p, 0.95 * q + 0.05 * s)  # polyak 0.95


def test_train_cycle_runs_the_configured_updates() -> None:
    torch.manual_seed(0)
    cfg = _cfg("rbsl")  # smoke: 6 recovery updates, then 4 goal updates
    agent = Agent(cfg, *_norms(), torch.Generator().manual_seed(0))
    calls: list[str] = []

    def goal_batch() -> Batch:
        calls.append("goal")
        return _batch(1)

    def recovery_batch() -> Batch:
        calls.append("recovery")
        return _batch(2)

    metrics = agent.train_cycle(goal_batch, recovery_batch)
    assert calls == ["recovery"] * cfg.recovery_updates + ["goal"] * cfg.goal_updates
    assert {"loss/critic", "loss/actor", "loss/q_r", "loss/q_c", "loss/actor_r"} <= set(metrics)
    assert all(np.isfinite(v) for v in metrics.values())


# ---------------------------------------------------------------------------------------------
# Acting: the switching rule (eq. 5)
# ---------------------------------------------------------------------------------------------


def _obs(n: int = 6, seed: int = 3) -> tuple[Tensor, Tensor]:
    gen = torch.Generator().manual_seed(seed)
    return torch.randn(n, OBS_DIM, generator=gen), torch.randn(n, 3, generator=gen)


def test_wgcsl_agent_never_switches() -> None:
    torch.manual_seed(0)
    agent = Agent(_cfg("wgcsl"), *_norms(), torch.Generator())
    assert agent.recovery is None
    o, g = _obs()
    d = agent.act(o, g)
    assert d.recovery.dtype == torch.bool and not d.recovery.any()
    assert torch.equal(d.q_c, torch.zeros(6))
    with torch.no_grad():
        assert torch.equal(d.action, agent.goal.actor(o, g))


def _constant_q_c(agent: Agent, value: float) -> None:
    """Make the recovery Q_C output ``value`` everywhere: zero last layer, bias = value."""
    assert agent.recovery is not None
    last = agent.recovery.q_c.net[-1]
    assert isinstance(last, nn.Linear)
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(value)


@pytest.mark.parametrize(("variant", "q_c", "switches"), [("paper", 0.6, True), ("paper", 0.5, False),
                                                        ("release", 0.6, False), ("release", 1.0, True)])  # fmt: skip
def test_switch_fires_at_the_converted_limit(variant: str, q_c: float, switches: bool) -> None:
    """l = 1.5 is Q_C > 0.559 on the paper's absorbing Q_C and Q_C > 0.954 on the release's count."""
    torch.manual_seed(0)
    agent = Agent(_cfg("rbsl", variant), *_norms(), torch.Generator())
    assert agent.recovery is not None
    assert agent.recovery.limit == pytest.approx(0.559 if variant == "paper" else 0.954, abs=1e-3)
    o, g = _obs()
    _constant_q_c(agent, q_c)
    d = agent.act(o, g)
    assert d.recovery.tolist() == [switches] * 6
    with torch.no_grad():
        expected = agent.recovery.actor(o, g) if switches else agent.goal.actor(o, g)
    assert torch.equal(d.action, expected)


def test_rbsl_agent_switches_when_q_c_above_limit() -> None:
    torch.manual_seed(0)
    agent = Agent(_cfg("rbsl"), *_norms(), torch.Generator())
    assert agent.recovery is not None
    limit = agent.recovery.limit
    o, g = _obs()
    with torch.no_grad():
        a_goal, a_rec = agent.goal.actor(o, g), agent.recovery.actor(o, g)
    assert not torch.allclose(a_goal, a_rec)  # two different policies

    _constant_q_c(agent, limit + 0.5)
    d = agent.act(o, g)
    assert d.recovery.all()
    assert d.q_c.tolist() == pytest.approx([limit + 0.5] * 6)
    assert torch.equal(d.action, a_rec)
    # use_recovery=False acts with pi_g whatever Q_C says
    d_off = agent.act(o, g, use_recovery=False)
    assert not d_off.recovery.any() and torch.equal(d_off.action, a_goal)

    _constant_q_c(agent, limit - 0.5)
    d = agent.act(o, g)
    assert not d.recovery.any()
    assert torch.equal(d.action, a_goal)


def test_rbsl_agent_switches_per_row() -> None:
    # Q_C(s, a, g) = o[0] (a linear layer reading the first normalised feature; identity normaliser)
    torch.manual_seed(0)
    agent = Agent(_cfg("rbsl"), *_norms(), torch.Generator())
    assert agent.recovery is not None
    reader = nn.Linear(OBS_DIM + 3 + 4, 1)
    with torch.no_grad():
        reader.weight.zero_()
        reader.weight[0, 0] = 1.0
        reader.bias.zero_()
    agent.recovery.q_c.net = MLP(reader)
    o, g = _obs(4)
    o[:, 0] = torch.tensor([0.0, 0.5, 1.5, 3.0])  # limit 0.954: pi_g, pi_g, pi_r, pi_r
    d = agent.act(o, g)
    assert d.q_c.tolist() == pytest.approx([0.0, 0.5, 1.5, 3.0])
    assert d.recovery.tolist() == [False, False, True, True]
    with torch.no_grad():
        a_goal, a_rec = agent.goal.actor(o, g), agent.recovery.actor(o, g)
    assert torch.equal(d.action[:2], a_goal[:2])
    assert torch.equal(d.action[2:], a_rec[2:])


# ---------------------------------------------------------------------------------------------
# Configs: variants, the release's per-task table, bad input, round trip
# ---------------------------------------------------------------------------------------------

# REFERENCE section 3, by expert share 1.0, 0.5, 0.2, 0.1, 0.0:
#   alpha: Reach 1 if expert in {0, 0.1} else 0; Pick 1 if in {0.5, 1} else 0;
#          Push 5 if 1, 1 if 0.5, else 0; Slide 2 if in {0.5, 1} else 0.
#   relabel probability: 0.0 for Push/Slide/Pick at expert share 0.5 or 1, else 1.0.
SHARES = (1.0, 0.5, 0.2, 0.1, 0.0)
MIXES = ("1-0", "0.5-0.5", "0.2-0.8", "0.1-0.9", "0-1")
RELEASE_ALPHA = {
    "reach": (0.0, 0.0, 0.0, 1.0, 1.0),
    "pickandplace": (1.0, 1.0, 0.0, 0.0, 0.0),
    "push": (5.0, 1.0, 0.0, 0.0, 0.0),
    "slide": (2.0, 2.0, 0.0, 0.0, 0.0),
}
RELEASE_RELABEL = {
    "reach": (1.0, 1.0, 1.0, 1.0, 1.0),
    "pickandplace": (0.0, 0.0, 1.0, 1.0, 1.0),
    "push": (0.0, 0.0, 1.0, 1.0, 1.0),
    "slide": (0.0, 0.0, 1.0, 1.0, 1.0),
}


@pytest.mark.parametrize("task", list(RELEASE_ALPHA))
def test_release_alpha_and_relabel_table(task: str) -> None:
    for i, (share, mix) in enumerate(zip(SHARES, MIXES, strict=True)):
        assert release_alpha(task, share) == RELEASE_ALPHA[task][i], (task, share)
        assert release_relabel_prob(task, share) == RELEASE_RELABEL[task][i], (task, share)
        cfg = resolve_config("rbsl", task, mix, variant="release")
        assert (cfg.alpha, cfg.relabel_prob) == (RELEASE_ALPHA[task][i], RELEASE_RELABEL[task][i]), (task, mix)


def test_release_variant_switches() -> None:
    paper, release = _cfg("rbsl"), _cfg("rbsl", "release")
    assert (paper.use_eps, paper.qc_absorbing, paper.neg_penalty, paper.shaping, paper.filtering) == (
        True, True, "zero_target", "paper", "paper",
    )  # fmt: skip
    assert paper.unsafe_end_rule and paper.alpha == 1.0 and paper.relabel_prob == 1.0
    assert release.use_eps is False
    assert release.qc_absorbing is False
    assert release.neg_penalty == "linear"
    assert release.shaping == "release"
    assert release.filtering == "release"
    assert release.unsafe_end_rule is False
    assert release.alpha == 1.0 and release.relabel_prob == 0.0  # push, expert share 0.5
    # the release's critic sees the policy's goals only, and weights every row by gamma^offset
    assert (paper.critic_original_share, paper.offset_all_rows) == (0.2, False)
    assert (release.critic_original_share, release.offset_all_rows) == (0.0, True)
    # each Q_C form has l = 1.5 on its own scale
    assert paper.q_c_limit == pytest.approx(0.559, abs=1e-3)
    assert release.q_c_limit == pytest.approx(0.954, abs=1e-3)
    # everything else is the same
    differ = {k for k, v in paper.to_dict().items() if release.to_dict()[k] != v}
    assert differ == {"variant", "use_eps", "qc_absorbing", "neg_penalty", "shaping", "filtering",
                      "unsafe_end_rule", "relabel_prob", "critic_original_share", "offset_all_rows",
                      "q_c_limit"}  # fmt: skip


def test_q_c_limit_follows_the_limit_and_the_q_c_form() -> None:
    # derived after the overrides: --set cost_limit and --set qc_absorbing both count
    assert _cfg("rbsl", cost_limit=3.0).q_c_limit == pytest.approx(constraint_limit(3.0, 0.98, 50, absorbing=True))
    assert _cfg("rbsl", qc_absorbing=False).q_c_limit == pytest.approx(0.954, abs=1e-3)
    assert _cfg("rbsl", "release", qc_absorbing=True).q_c_limit == pytest.approx(0.559, abs=1e-3)
    # an explicit q_c_limit is used as given
    assert _cfg("rbsl", q_c_limit=0.3).q_c_limit == 0.3
    # another limit at evaluation: converted for the run's form, in both units in the record
    cfg = _cfg("rbsl").with_cost_limit(0.5)
    assert cfg.q_c_limit == pytest.approx(constraint_limit(0.5, 0.98, 50, absorbing=True))
    assert cfg.limit_record() == {
        "per_episode": 0.5,
        "q_c": cfg.q_c_limit,
        "q_c_form": "absorbing",
        "used_by": "switching (eq. 5) and pi_r (eq. 10)",
    }
    assert _cfg("rbsl", "release").limit_record()["q_c_form"] == "discounted count"  # type: ignore[index]
    assert _cfg("wgcsl").limit_record() is None
    for bad in (-0.1, 51.0, float("nan"), float("inf")):
        with pytest.raises(InvalidOptionError, match="cost limit"):
            _cfg("rbsl").with_cost_limit(bad)
        with pytest.raises(InvalidOptionError, match="cost limit"):
            _cfg("rbsl", cost_limit=bad)


def test_configs_written_before_q_c_limit_keep_their_threshold() -> None:
    # before q_c_limit existed every Q_C form used the release's conversion, AM-lag its amlag_threshold
    old = _cfg("rbsl").to_dict()
    del old["q_c_limit"]
    assert TrainConfig.from_dict(old).q_c_limit == pytest.approx(constraint_limit(1.5, 0.98, 50, absorbing=False))
    am = _cfg("amlag", "release").to_dict()
    del am["q_c_limit"]
    am["amlag_threshold"] = 3.18
    assert TrainConfig.from_dict(am).q_c_limit == 3.18


@pytest.mark.parametrize("algo", ["gcsl", "wgcsl"])
def test_baselines_do_not_get_rbsl_unsafe_end_rule(algo: str) -> None:
    # The unsafe-ending rule is RbSL's own addition to eq. 6; GCSL relabels all goals and
    # AWGCSL has no such check (REFERENCE section 4).
    cfg = resolve_config(algo, "push", "0.5-0.5")
    assert cfg.unsafe_end_rule is False


@pytest.mark.parametrize("algo", ["gcsl", "wgcsl"])
def test_release_variant_keeps_baselines_as_their_authors_built_them(algo: str) -> None:
    # variant="release" is RbSL's release; the baselines keep their authors' settings (GCSL at
    # push 0.5-0.5 would otherwise get relabel_prob 0.0, plain behaviour cloning).
    cfg = resolve_config(algo, "push", "0.5-0.5", variant="release")
    assert cfg.relabel_prob == 1.0
    if algo == "wgcsl":
        assert cfg.use_eps is True


def test_presets_and_baw_delta() -> None:
    smoke = _cfg("wgcsl")
    assert (smoke.hidden, smoke.layers, smoke.batch_size, smoke.queue_size) == (32, 2, 64, 2_000)
    paper = resolve_config("wgcsl", "push", "0.5-0.5", preset="paper")
    assert (paper.hidden, paper.layers, paper.batch_size, paper.cycles) == (256, 3, 512, 10_000)
    assert paper.recovery_batch_size == 512  # the release: one batch size for both sides
    # a config written before the field existed used one batch size for both sides
    old = resolve_config("rbsl", "push", "0.5-0.5", preset="paper").to_dict()
    del old["recovery_batch_size"]
    assert TrainConfig.from_dict(old).recovery_batch_size == 512
    tiny = resolve_config("rbsl", "push", "0.5-0.5")
    assert (tiny.batch_size, tiny.recovery_batch_size, tiny.goal_updates, tiny.recovery_updates) == (256, 128, 20, 30)
    assert (paper.gamma, paper.polyak, paper.lr_goal, paper.lr_recovery) == (0.98, 0.9, 5e-4, 1e-3)  # AWGCSL
    assert resolve_config("rbsl", "push", "0.5-0.5", preset="paper").polyak == 0.95  # the RbSL release
    assert smoke.baw_delta == 0.01
    assert resolve_config("wgcsl", "reach", "0.1-0.9").baw_delta == 0.15
    # overrides win over presets and variants
    assert _cfg("rbsl", "release", alpha=3.0, hidden=8).alpha == 3.0


@pytest.mark.parametrize(
    ("args", "kwargs"),
    [
        (("dqn", "push", "0.5-0.5"), {}),
        (("rbsl", "push", "0.5-0.5"), {"preset": "huge"}),
        (("rbsl", "push", "0.5-0.5"), {"variant": "mixed"}),
        (("rbsl", "push", "0.5-0.5"), {"not_a_field": 1}),
        (("rbsl", "push", "0.5-0.6"), {}),
        (("rbsl", "push", "half"), {}),
        (("rbsl", "push", "0.5-0.5"), {"seed": -1}),
        (("rbsl", "push", "0.5-0.5"), {"recovery_batch_size": 0}),
        (("rbsl", "push", "0.5-0.5"), {"cycles": -3}),
        (("rbsl", "push", "0.5-0.5"), {"hidden": 2.5}),
    ],
)
def test_resolve_config_rejects(args: tuple[str, str, str], kwargs: dict[str, object]) -> None:
    with pytest.raises(InvalidOptionError):
        resolve_config(*args, **kwargs)  # type: ignore[arg-type]


def test_resolve_config_rejects_unknown_task() -> None:
    with pytest.raises(RbslError, match="nowhere"):
        resolve_config("rbsl", "nowhere", "0.5-0.5")


def test_train_config_round_trip() -> None:
    cfg = _cfg("rbsl", "release", seed=4)
    d = json.loads(json.dumps(cfg.to_dict()))  # through JSON, as config.json
    assert TrainConfig.from_dict(d) == cfg
    assert cfg.expert_share == 0.5
    with pytest.raises(InvalidOptionError, match="bogus"):
        TrainConfig.from_dict({**d, "bogus": 1})


# ---------------------------------------------------------------------------------------------
# Checkpoints
# ---------------------------------------------------------------------------------------------


def _trained_agent(seed: int) -> tuple[Agent, torch.Generator]:
    torch.manual_seed(seed)
    data = torch.randn(200, OBS_DIM) * 3.0 + 1.0
    obs_norm, goal_norm = Normalizer.fit(data), Normalizer.fit(torch.randn(200, 3) + 0.5)  # not the identity
    gen = torch.Generator().manual_seed(seed)
    agent = Agent(_cfg("rbsl"), obs_norm, goal_norm, gen)
    assert agent.recovery is not None
    b = _batch(seed)
    for _ in range(3):
        agent.recovery.update(b)
        agent.goal.update(b)
    agent.goal.update_targets()
    agent.recovery.update_targets()
    return agent, gen


def _fresh_agent(gen: torch.Generator) -> Agent:
    # as rbsl_lab.train.load_agent does: identity normalisers, overwritten by the state dict
    torch.manual_seed(123)
    return Agent(_cfg("rbsl"), *_norms(), gen)


def test_checkpoint_round_trip(tmp_path: Path) -> None:
    agent, gen = _trained_agent(0)
    assert isinstance(agent.goal, GoalPolicy)
    rng = np.random.default_rng(42)
    rng.random(3)  # move the stream along
    path = tmp_path / "checkpoints" / "latest.pt"
    save_checkpoint(
        path,
        {
            "cycle": 7,
            "agent": agent.state_dict(),
            "optimizers": {k: o.state_dict() for k, o in agent.optimizers().items()},
            "np_rng": rng.bit_generator.state,
            "torch_generator": gen.get_state(),
            "queue": agent.goal.queue.state_dict(),
        },
    )
    assert not list(path.parent.glob(".*.tmp"))  # atomic: no temporary left behind
    expected_stream = rng.random(5)

    state = load_checkpoint(path)  # weights_only=True
    assert state["cycle"] == 7
    gen2 = torch.Generator().manual_seed(999)
    fresh = _fresh_agent(gen2)
    assert isinstance(fresh.goal, GoalPolicy)
    o, g = _obs(8)
    o[:, 1] = 0.9  # the trained Q_C is arbitrary; the recovery mask is compared, whatever it is
    before = fresh.act(o, g)
    fresh.load_state_dict(state["agent"])
    for k, opt in fresh.optimizers().items():
        opt.load_state_dict(state["optimizers"][k])
    gen2.set_state(state["torch_generator"])
    fresh.goal.queue.load_state_dict(state["queue"])

    d_old, d_new = agent.act(o, g), fresh.act(o, g)
    assert not torch.equal(before.action, d_old.action)  # the load did something
    assert torch.equal(d_old.action, d_new.action)
    assert torch.equal(d_old.recovery, d_new.recovery)
    assert torch.equal(d_old.q_c, d_new.q_c)
    assert d_new.recovery.dtype == torch.bool
    # normaliser statistics travel with the weights
    assert fresh.goal.actor.obs_norm.mean.tolist() == pytest.approx(agent.goal.actor.obs_norm.mean.tolist())
    assert fresh.goal.queue.threshold() == agent.goal.queue.threshold()

    # the numpy stream continues where it was saved
    rng2 = np.random.default_rng(0)
    rng2.bit_generator.state = state["np_rng"]
    np.testing.assert_array_equal(rng2.random(5), expected_stream)

    # and so does training: one more identical update on both gives identical weights
    b = _batch(5)
    assert agent.recovery is not None and fresh.recovery is not None
    agent.recovery.update(b)
    fresh.recovery.update(b)
    agent.goal.update(b)
    fresh.goal.update(b)
    sd_old, sd_new = agent.state_dict(), fresh.state_dict()
    assert sd_old.keys() == sd_new.keys()
    for k in sd_old:
        assert torch.equal(sd_old[k], sd_new[k]), k


def test_truncated_or_missing_checkpoint_raises(tmp_path: Path) -> None:
    agent, _ = _trained_agent(1)
    path = tmp_path / "latest.pt"
    save_checkpoint(path, {"agent": agent.state_dict()})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(RunDirError, match="not a readable checkpoint"):
        load_checkpoint(path)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(RunDirError):
        load_checkpoint(tmp_path / "junk.pt")
    with pytest.raises(RunDirError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_checkpoint_refuses_pickled_objects(tmp_path: Path) -> None:
    # weights_only=True: an arbitrary Python object (here a whole config) is not unpickled
    path = tmp_path / "obj.pt"
    torch.save({"cfg": _cfg("rbsl")}, path)
    with pytest.raises(RunDirError):
        load_checkpoint(path)
