"""Run configuration: one frozen dataclass, presets for its size, and the paper/release variants.

Every field is a documented switch. ``resolve_config`` builds a config from the command line's
choices (algorithm, task, mixture, seed, preset, variant) and is the only place that knows the
presets and the release's per-task rules, so a run's ``config.json`` says exactly what ran.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from rbsl_lab.algos.config_fields import check_field, check_work_size
from rbsl_lab.algos.cost_critic import constraint_limit
from rbsl_lab.data.mixtures import normalize_mixture, parse_mixture
from rbsl_lab.envs.tasks import HORIZON, get_task
from rbsl_lab.errors import InvalidOptionError

ALGOS: tuple[str, ...] = ("gcsl", "wgcsl", "gofar", "amlag", "rbsl")
PRESETS: tuple[str, ...] = ("smoke", "tiny", "small", "paper")
VARIANTS: tuple[str, ...] = ("paper", "release")

#: The release's AM-lag threshold on its Q_C scale (fixed, not converted from l).
RELEASE_AMLAG_THRESHOLD = 3.18


def check_cost_limit(limit: float) -> None:
    """Raise :class:`InvalidOptionError` unless ``0 <= limit <= T`` (violations per episode)."""
    if not (math.isfinite(limit) and 0.0 <= limit <= HORIZON):
        raise InvalidOptionError(f"the cost limit l must be in [0, {HORIZON}] violations per episode, got {limit}")


@dataclass(frozen=True)
class TrainConfig:
    """Everything that defines a training run (written as ``config.json`` in the run directory).

    Every field is checked on construction against its rule in
    :data:`~rbsl_lab.algos.config_fields.FIELD_RULES` (quoted as "Allowed" below), whether the
    config comes from ``resolve_config``, ``--set`` or a ``config.json`` read back.

    Attributes:
        algo: ``gcsl``, ``wgcsl``, ``gofar``, ``amlag`` or ``rbsl``.
            Allowed: one of gcsl, wgcsl, gofar, amlag, rbsl.
        task: Short task name.
            Allowed: one of reach, push, pickandplace, slide, panda_push.
        mix: Expert-random mixture, e.g. ``"0.5-0.5"``.
            Allowed: an EXPERT-RANDOM mixture summing to 1.
        seed: Run seed (network init, sampling).
            Allowed: a whole number from 0 to 4,294,967,295.
        preset: ``smoke``, ``tiny``, ``small`` or ``paper`` (sizes below; ``small`` trains on the
            larger cached datasets of :mod:`rbsl_lab.data.cache`).
            Allowed: one of smoke, tiny, small, paper.
        variant: ``paper`` or ``release`` (RbSL's documented differences, fields below; the
            baselines follow their authors' code under either).
            Allowed: one of paper, release.
        hidden: Hidden width of every network.
            Allowed: a whole number from 1 to 1,024.
        layers: Hidden layers of every network.
            Allowed: a whole number from 1 to 8.
        batch_size: Transitions per goal-side (and discriminator) gradient update.
            Allowed: a whole number from 1 to 16,384.
        recovery_batch_size: Transitions per recovery-side update (RbSL; the release: 512, as
            its goal side). Each recovery update also runs Q_r on ``neg_actions`` candidates
            per state, so this side takes ~75% of an RbSL cycle at equal batches; the tiny
            preset halves its batch.
            Allowed: a whole number from 1 to 16,384.
        cycles: Training cycles; each runs the recovery updates, then the goal updates, then a
            Polyak update of all target networks.
            Allowed: a whole number from 1 to 10,000,000.
        goal_updates: Goal-side updates per cycle (release: 20).
            Allowed: a whole number from 1 to 10,000.
        recovery_updates: Recovery-side updates per cycle (release: 30; RbSL only).
            Allowed: a whole number from 1 to 10,000.
        lr_goal: Adam learning rate of the goal side (5e-4).
            Allowed: in (0, 1].
        lr_recovery: Adam learning rate of the recovery side (1e-3).
            Allowed: in (0, 1].
        gamma: Discount (0.98).
            Allowed: in (0, 1).
        polyak: Target-network Polyak coefficient (RbSL release 0.95; AWGCSL 0.9).
            Allowed: in [0, 1].
        eval_every: Cycles between evaluations.
            Allowed: a whole number from 1 to 10,000,000.
        eval_episodes: Episodes per periodic evaluation.
            Allowed: a whole number from 1 to 10,000.
        final_episodes: Episodes of the final evaluation.
            Allowed: a whole number from 1 to 10,000.
        log_every: Cycles between metric lines (averaged over the cycles).
            Allowed: a whole number from 1 to 10,000,000.
        relabel_prob: Probability of relabelling a goal for the policy (eq. 6).
            Allowed: in [0, 1].
        critic_original_share: Share of critic samples that keep their original goal (WGCSL: 0.2;
            the RbSL release: 0, its critic sees the policy's relabelled goals only).
            Allowed: in [0, 1].
        offset_all_rows: Eq. 7's ``gamma^(t' - t)`` on every row, ``t'`` the drawn future index
            even where the goal was not relabelled (the release); default: a row that keeps its
            original goal gets the factor 1.
            Allowed: true or false.
        unsafe_end_rule: Paper eq. 6: trajectories ending in the unsafe area keep their goal
            (RbSL only; the release and the baselines have no such rule).
            Allowed: true or false.
        use_eps: Paper eq. 7's eps(A) factor (release: dropped).
            Allowed: true or false.
        adv_clip: Upper clip of exp(A) (10).
            Allowed: in (0, 1e+06].
        eps: eps(A) for A <= A_hat (0.05).
            Allowed: in [0, 1].
        baw_delta: Percentile rise per batch (0.15 Reach, 0.01 others).
            Allowed: in [0, 100].
        baw_max: Final percentile (80).
            Allowed: in [0, 100].
        queue_size: Advantage FIFO size (50,000).
            Allowed: a whole number from 1 to 10,000,000.
        alpha: TD3+BC trade-off of eq. 8 (paper: a hyperparameter with no value given; 1.0 here;
            release: per task and mixture).
            Allowed: in [0, 1e+06].
        qc_absorbing: Paper eq. 9's ``(1 - c)`` factor in the Q_C target (release: none).
            Allowed: true or false.
        neg_penalty: Negative-action penalty: ``zero_target`` (paper), ``linear`` (release) or
            ``none`` (no penalty and no candidate actions: the ablation).
            Allowed: one of zero_target, linear, none.
        neg_actions: Uniform candidate actions per state for the penalty (10).
            Allowed: a whole number from 1 to 1,000.
        shaping: Cost shaping of eq. 12: ``paper`` or ``release`` (a no-op).
            Allowed: one of paper, release.
        filtering: D_rec filtering: ``paper`` (R > 0 and C > 0), ``release`` (expert part with
            a cost step; all data for Reach) or ``none`` (every episode: the ablation).
            Allowed: one of paper, release, none.
        lam: Fixed Lagrange multiplier of eq. 10 (10).
            Allowed: in [0, 1e+06].
        cost_limit: Constraint limit l in violations per episode (1.5), for eq. 5 and eq. 10.
            Allowed: in [0, 50].
        q_c_limit: The same limit on Q_C's per-step scale, l' (what the switch and pi_r's loss
            compare Q_C with; AM-lag: its multiplier's threshold). ``resolve_config`` derives it
            from ``cost_limit`` for the Q_C form in use (:func:`constraint_limit`): RbSL's
            absorbing Q_C 0.559, its release form 0.954, AM-lag's (non-absorbing) 0.954; the
            release's AM-lag fixes it at 3.18. ``nan`` until resolved.
            Allowed: in [0, 1e+06].
        disc_updates: GoFAR: discriminator updates per cycle (20).
            Allowed: a whole number from 1 to 10,000.
        disc_lr: GoFAR: discriminator learning rate (5e-4).
            Allowed: in (0, 1].
        disc_hidden: GoFAR: discriminator width (3 tanh layers; 256 in GoFAR).
            Allowed: a whole number from 1 to 1,024.
        grad_penalty: GoFAR: discriminator gradient-penalty weight (0.01).
            Allowed: in [0, 1e+06].
        goal_chaining: AM-lag: goal chaining on half the batch (release: off).
            Allowed: true or false.
        pid: AM-lag: adapt the multiplier with the PID Lagrangian (release: fixed).
            Allowed: true or false.
        pid_kp: AM-lag: proportional gain (10).
            Allowed: in [0, 1e+06].
        pid_ki: AM-lag: integral gain (0.003).
            Allowed: in [0, 1e+06].
        pid_kd: AM-lag: derivative gain (0.001).
            Allowed: in [0, 1e+06].
        lagrange_init: AM-lag: initial (release: fixed) multiplier (10).
            Allowed: in [0, 1e+06].
        threads: Torch CPU threads (1 is fastest at the tiny size).
            Allowed: a whole number from 1 to 256.
        bf16: Run the networks' hidden layers under bfloat16 autocast (weights, output layers,
            losses and optimiser state stay float32). Faster at 3 x 256 on a CPU with bf16
            instructions; at 3 x 128 between 0.84x and 1.37x the default in the measured runs
            (``benchmarks/update_speed.py``); it changes the
            floats, so it is off by default (the README reports a 3-seed same-seed comparison).
            Allowed: true or false.
        onednn: Run the networks' linear layers (forward and backward; GoFAR's small
            discriminator excepted) on oneDNN's float32 kernels instead of MKL's
            (:mod:`rbsl_lab.algos.onednn`). On CPUs where MKL takes a
            slower path (AMD: AVX2 where oneDNN runs AVX-512) this is faster at 3 x 256 and
            about even at 3 x 128 (``benchmarks/update_speed.py``); the same float32 math summed in
            another order changes the last bits, so it is off by default (README "Faster
            updates").
            Allowed: true or false.
        side_threads: RbSL: run a cycle's recovery updates and goal updates at the same time on
            two threads (``threads`` torch threads each). Both sides' batches are drawn first, in
            the order a sequential cycle draws them, and the sides share no tensor, so the
            results are bit-identical; it only pays with two free cores. Other algorithms
            ignore it.
            Allowed: true or false.
        tensorboard: Also write every metric line as TensorBoard scalars to an event file
            beside ``metrics.jsonl`` (:mod:`rbsl_lab.tensorboard_log`; needs the
            ``tensorboard`` extra). Changes nothing in the training.
            Allowed: true or false.
    """

    algo: str
    task: str
    mix: str
    seed: int = 0
    preset: str = "tiny"
    variant: str = "paper"
    hidden: int = 128
    layers: int = 3
    batch_size: int = 256
    recovery_batch_size: int = 128
    cycles: int = 150
    goal_updates: int = 20
    recovery_updates: int = 30
    lr_goal: float = 5e-4
    lr_recovery: float = 1e-3
    gamma: float = 0.98
    polyak: float = 0.95
    eval_every: int = 50
    eval_episodes: int = 20
    final_episodes: int = 100
    log_every: int = 10
    relabel_prob: float = 1.0
    critic_original_share: float = 0.2
    offset_all_rows: bool = False
    unsafe_end_rule: bool = True
    use_eps: bool = True
    adv_clip: float = 10.0
    eps: float = 0.05
    baw_delta: float = 0.01
    baw_max: float = 80.0
    queue_size: int = 50_000
    alpha: float = 1.0
    qc_absorbing: bool = True
    neg_penalty: str = "zero_target"
    neg_actions: int = 10
    shaping: str = "paper"
    filtering: str = "paper"
    lam: float = 10.0
    cost_limit: float = 1.5
    q_c_limit: float = float("nan")
    disc_updates: int = 20
    disc_lr: float = 5e-4
    disc_hidden: int = 64
    grad_penalty: float = 0.01
    goal_chaining: bool = True
    pid: bool = True
    pid_kp: float = 10.0
    pid_ki: float = 0.003
    pid_kd: float = 0.001
    lagrange_init: float = 10.0
    threads: int = 1
    bf16: bool = False
    onednn: bool = False
    side_threads: bool = False
    tensorboard: bool = False

    def __post_init__(self) -> None:
        """Check every field against its rule in ``FIELD_RULES`` (ints given for floats become floats).

        Raises:
            InvalidOptionError: naming the first field outside its rule.
        """
        for f in fields(self):
            value = check_field(f.name, getattr(self, f.name))
            if value is not getattr(self, f.name):
                object.__setattr__(self, f.name, value)
        check_work_size(self.batch_size, self.recovery_batch_size, self.neg_actions, self.hidden, self.disc_hidden)

    def to_dict(self) -> dict[str, Any]:
        """The config as a JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        """Rebuild from :meth:`to_dict` output; unknown keys are an error.

        Configs written by earlier versions get what they ran with back (a resumed run must go
        on as it started): without ``recovery_batch_size``, ``batch_size`` on both sides;
        without ``q_c_limit``, the release's conversion of ``cost_limit`` (which every Q_C form
        then used), or AM-lag's ``amlag_threshold``.
        """
        d = dict(d)
        if "q_c_limit" not in d:
            legacy = d.pop("amlag_threshold", None)
            if d.get("algo") == "amlag" and legacy is not None:
                d["q_c_limit"] = legacy
            elif "cost_limit" in d:
                d["q_c_limit"] = constraint_limit(d["cost_limit"], d.get("gamma", 0.98), HORIZON, absorbing=False)
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise InvalidOptionError(f"unknown config key(s): {', '.join(unknown)}")
        missing = [k for k in ("algo", "task", "mix") if k not in d]
        if missing:
            raise InvalidOptionError(f"lacks {', '.join(missing)}")
        if "recovery_batch_size" not in d and "batch_size" in d:
            d = {**d, "recovery_batch_size": d["batch_size"]}
        cfg = cls(**d)
        if math.isnan(cfg.q_c_limit):
            raise InvalidOptionError("q_c_limit is nan (an unresolved config; resolve_config derives it)")
        return cfg

    @property
    def q_c_absorbing(self) -> bool:
        """Whether this run's Q_C is the absorbing form of eq. 9 (AM-lag's never is)."""
        return self.qc_absorbing and self.algo == "rbsl"

    def limit_record(self) -> dict[str, Any] | None:
        """The constraint limit this run uses, in both units; ``None`` for algorithms without one.

        Returns:
            ``{"per_episode": l, "q_c": l', "q_c_form": "absorbing" | "discounted count",
            "used_by": ...}`` for RbSL (switching, eq. 5, and pi_r's loss, eq. 10) and AM-lag
            (its multiplier's threshold).
        """
        if self.algo not in ("rbsl", "amlag"):
            return None
        return {
            "per_episode": self.cost_limit,
            "q_c": self.q_c_limit,
            "q_c_form": "absorbing" if self.q_c_absorbing else "discounted count",
            "used_by": "switching (eq. 5) and pi_r (eq. 10)" if self.algo == "rbsl" else "the Lagrange multiplier",
        }

    def with_cost_limit(self, limit: float) -> TrainConfig:
        """This config at another limit ``l`` (violations per episode), ``q_c_limit`` converted.

        Raises:
            InvalidOptionError: ``limit`` is not a number in ``[0, T]``.
        """
        check_cost_limit(limit)
        return replace(
            self, cost_limit=limit, q_c_limit=constraint_limit(limit, self.gamma, HORIZON, self.q_c_absorbing)
        )

    @property
    def updates_per_cycle(self) -> int:
        """Gradient updates per cycle: goal side, plus recovery (RbSL) or discriminator (GoFAR)."""
        extra = {"rbsl": self.recovery_updates, "gofar": self.disc_updates}.get(self.algo, 0)
        return self.goal_updates + extra

    @property
    def expert_share(self) -> float:
        """The mixture's expert share."""
        return parse_mixture(self.mix)[0]


_PRESETS: dict[str, dict[str, Any]] = {
    "smoke": dict(
        hidden=32, layers=2, batch_size=64, recovery_batch_size=64, cycles=6, goal_updates=4, recovery_updates=6,
        eval_every=3, eval_episodes=2, final_episodes=4, log_every=2, queue_size=2_000,
        disc_updates=4, disc_hidden=32,
    ),
    "tiny": dict(
        hidden=128, layers=3, batch_size=256, recovery_batch_size=128, cycles=150, goal_updates=20, recovery_updates=30,
        eval_every=50, eval_episodes=20, final_episodes=100, log_every=10,
    ),
    "small": dict(
        hidden=256, layers=3, batch_size=256, recovery_batch_size=128, cycles=400, goal_updates=20, recovery_updates=30,
        lr_goal=1e-3, eval_every=50, eval_episodes=50, final_episodes=100, log_every=10, disc_hidden=256,
    ),
    "paper": dict(
        hidden=256, layers=3, batch_size=512, recovery_batch_size=512, cycles=500 * 20, goal_updates=20,
        recovery_updates=30, eval_every=20, eval_episodes=60, final_episodes=100, log_every=20, disc_hidden=256,
    ),
}  # fmt: skip

#: Per-task changes to a preset: Push needs more goal-side updates than the other tasks to
#: learn from 2,000 expert episodes (GCSL 1-0, seed 0: 0.38-0.44 final after 8,000-12,000
#: updates, README "Results"), so the small preset gives it 40 per cycle (16,000 in all).
_TASK_PRESETS: dict[tuple[str, str], dict[str, Any]] = {
    ("small", "push"): dict(goal_updates=40),
}


def release_alpha(task: str, expert_share: float) -> float:
    """The release's TD3+BC alpha per task and mixture (REFERENCE section 3)."""
    e = round(expert_share, 6)
    if task == "reach":
        return 1.0 if e in (0.0, 0.1) else 0.0
    if task == "pickandplace":
        return 1.0 if e in (0.5, 1.0) else 0.0
    if task == "push":
        return 5.0 if e == 1.0 else 1.0 if e == 0.5 else 0.0
    return 2.0 if e in (0.5, 1.0) else 0.0


def release_relabel_prob(task: str, expert_share: float) -> float:
    """The release's relabelling probability: 0 for Push/Slide/Pick at expert share 0.5 or 1."""
    if task in ("push", "slide", "pickandplace") and round(expert_share, 6) in (0.5, 1.0):
        return 0.0
    return 1.0


def resolve_config(
    algo: str,
    task: str,
    mix: str,
    seed: int = 0,
    preset: str = "tiny",
    variant: str = "paper",
    **overrides: Any,
) -> TrainConfig:
    """The full config for a run.

    Raises:
        InvalidOptionError: unknown algorithm, preset, variant or override; a mixture that does
            not parse or sum to 1; a negative seed.
    """
    if algo not in ALGOS:
        raise InvalidOptionError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")
    if preset not in PRESETS:
        raise InvalidOptionError(f"unknown preset {preset!r}; valid: {', '.join(PRESETS)}")
    if variant not in VARIANTS:
        raise InvalidOptionError(f"unknown variant {variant!r}; valid: {', '.join(VARIANTS)}")
    if seed < 0:
        raise InvalidOptionError(f"seed must be >= 0, got {seed}")
    spec = get_task(task)
    share, _ = parse_mixture(mix)
    names = {f.name for f in fields(TrainConfig)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise InvalidOptionError(f"unknown config field(s): {', '.join(unknown)}")
    for name, value in overrides.items():  # each override named on its own, before any combination
        check_field(name, value)
    mix = normalize_mixture(mix)  # one spelling per mixture: 0.10-0.90 is the paper's 0.1-0.9
    cfg = TrainConfig(algo=algo, task=spec.name, mix=mix, seed=seed, preset=preset, variant=variant)
    cfg = replace(cfg, **_PRESETS[preset], baw_delta=0.15 if spec.name == "reach" else 0.01)
    cfg = replace(cfg, **_TASK_PRESETS.get((preset, spec.name), {}))
    if algo != "rbsl":
        # The baselines as their authors built them: no unsafe-ending rule (it is RbSL's eq. 6),
        # AWGCSL's Polyak coefficient 0.9, GoFAR without relabelling and with lr 1e-3, AM with
        # HER's relabelling share 0.8. The release variant is RbSL's, except for AM-lag's.
        cfg = replace(cfg, unsafe_end_rule=False)
        if algo == "wgcsl":
            cfg = replace(cfg, polyak=0.9)
        if algo == "gofar":
            cfg = replace(cfg, relabel_prob=0.0, critic_original_share=1.0, lr_goal=1e-3)
        if algo == "amlag":
            cfg = replace(cfg, relabel_prob=0.8)
            if variant == "release":
                cfg = replace(cfg, pid=False, q_c_limit=RELEASE_AMLAG_THRESHOLD, goal_chaining=False)
    elif variant == "release":
        cfg = replace(
            cfg,
            unsafe_end_rule=False,
            use_eps=False,
            qc_absorbing=False,
            neg_penalty="linear",
            shaping="release",
            filtering="release",
            alpha=release_alpha(spec.name, share),
            relabel_prob=release_relabel_prob(spec.name, share),
            critic_original_share=0.0,
            offset_all_rows=True,
        )
    cfg = replace(cfg, **overrides)
    if math.isnan(cfg.q_c_limit):  # derived after the overrides, so --set cost_limit / qc_absorbing count
        cfg = cfg.with_cost_limit(cfg.cost_limit)
    else:
        check_cost_limit(cfg.cost_limit)
    return cfg


#: Config fields that cannot change a run's numbers, so two runs that differ only in them are
#: comparable: the seed (tables average over it), how many threads run it (``threads``,
#: ``side_threads``: bit-identical by construction), how often train metrics are logged and
#: whether they are also written for TensorBoard. The output path is not a config field.
NON_IDENTITY_FIELDS: tuple[str, ...] = ("seed", "threads", "side_threads", "log_every", "tensorboard")

#: A run's identity: ``(field, value)`` pairs of every field not in :data:`NON_IDENTITY_FIELDS`.
Identity = tuple[tuple[str, Any], ...]


def run_identity(cfg: TrainConfig) -> Identity:
    """Which runs are comparable: every config field but those in :data:`NON_IDENTITY_FIELDS`.

    Two runs with equal identities differ at most in their seed and in fields that cannot change
    their numbers, so a table may average them over seeds; two with equal identity and seed are
    the same run. Tables, the terminal app and the studies all group by this.

    Args:
        cfg: A resolved config (``config.json`` read back).

    Returns:
        The ``(field, value)`` pairs in field order (hashable; floats as stored).
    """
    return tuple((k, v) for k, v in cfg.to_dict().items() if k not in NON_IDENTITY_FIELDS)


def config_overrides(cfg: TrainConfig) -> dict[str, Any]:
    """The identity fields where ``cfg`` differs from its preset and variant (``--set``).

    Args:
        cfg: A resolved config.

    Returns:
        ``field -> value`` in field order; empty for a run of its preset as resolved. Fields of
        :data:`NON_IDENTITY_FIELDS` are never listed.
    """
    base = resolve_config(cfg.algo, cfg.task, cfg.mix, cfg.seed, cfg.preset, cfg.variant).to_dict()
    return {
        k: v
        for k, v in cfg.to_dict().items()
        if k not in NON_IDENTITY_FIELDS and not (base[k] == v or (_is_nan(base[k]) and _is_nan(v)))
    }


def _is_nan(value: Any) -> bool:
    return isinstance(value, float) and math.isnan(value)


def format_overrides(overrides: dict[str, Any]) -> str:
    """``field=value`` pairs separated by spaces (``""`` for none), floats in their short form."""
    return " ".join(f"{k}={_short(v)}" for k, v in overrides.items())


def _short(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
