"""An algorithm as one object: its networks, one training cycle, and how it acts.

``gcsl`` and ``wgcsl`` are a :class:`GoalPolicy` alone, ``gofar`` a :class:`GoFAR`, ``amlag`` an
:class:`AMLag`; ``rbsl`` is a :class:`GoalPolicy` plus a :class:`RecoveryPolicy` and acts by the
switching rule (eq. 5). A training cycle follows the release: the recovery updates (RbSL) or
discriminator updates (GoFAR), then the goal updates, then one Polyak step of every target
network. With ``side_threads`` (RbSL) the two sides' updates of a cycle run on two threads at
once, on batches drawn beforehand in the sequential order: the same results.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor, nn

from rbsl_lab.algos.amlag import AMLag, goal_chaining_permutation
from rbsl_lab.algos.batch import Batch
from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.algos.goal_policy import GoalPolicy
from rbsl_lab.algos.gofar import GoFAR
from rbsl_lab.algos.nets import Normalizer, set_bf16, set_onednn
from rbsl_lab.algos.recovery_policy import RecoveryPolicy
from rbsl_lab.algos.switching import switch, switched_action


@dataclass(frozen=True)
class Decision:
    """What the agent did for a batch of states.

    Attributes:
        action: Actions ``(B, 4)``.
        recovery: ``(B,)`` whether the recovery policy acted.
        q_c: ``Q_C(s, pi_g(s, g), g)`` ``(B,)`` (zeros for algorithms without Q_C).
    """

    action: Tensor
    recovery: Tensor
    q_c: Tensor


class Agent(nn.Module):
    """The networks of one algorithm.

    Args:
        cfg: The run config.
        obs_norm: Observation normaliser (fit on the training data).
        goal_norm: Goal normaliser.
        generator: Torch generator for sampling inside updates.
        rng: Numpy generator for goal chaining (AM-lag).
    """

    def __init__(
        self,
        cfg: TrainConfig,
        obs_norm: Normalizer,
        goal_norm: Normalizer,
        generator: torch.Generator,
        rng: np.random.Generator | None = None,
    ):
        super().__init__()
        self.cfg = cfg
        self.rng = rng if rng is not None else np.random.default_rng(cfg.seed)
        self.goal: GoalPolicy | GoFAR | AMLag
        if cfg.algo == "gofar":
            self.goal = GoFAR(cfg, obs_norm, goal_norm, generator)
        elif cfg.algo == "amlag":
            self.goal = AMLag(cfg, obs_norm, goal_norm, generator)
        else:
            self.goal = GoalPolicy(cfg, obs_norm, goal_norm)
        self.recovery = RecoveryPolicy(cfg, obs_norm, goal_norm, generator) if cfg.algo == "rbsl" else None
        set_bf16(self, cfg.bf16)
        set_onednn(self, cfg.onednn)
        self._side_pool: ThreadPoolExecutor | None = None

    def train_cycle(
        self, goal_batch: Callable[[], Batch], recovery_batch: Callable[[], Batch] | None
    ) -> dict[str, float]:
        """One cycle of updates; returns the metrics averaged over its updates."""
        sums: dict[str, Tensor] = {}
        counts: dict[str, int] = {}

        def add(metrics: dict[str, Tensor]) -> None:
            for k, v in metrics.items():
                sums[k] = sums[k] + v if k in sums else v
                counts[k] = counts.get(k, 0) + 1

        if self.recovery is not None and self.cfg.side_threads:
            assert recovery_batch is not None and isinstance(self.goal, GoalPolicy)
            for m in self._cycle_on_two_threads(goal_batch, recovery_batch):
                add(m)
            self.goal.update_targets()
            self.recovery.update_targets()
            return {k: float(v) / counts[k] for k, v in sums.items()}
        if self.recovery is not None:
            assert recovery_batch is not None
            for _ in range(self.cfg.recovery_updates):
                add(self.recovery.update(recovery_batch()))
        goal = self.goal
        if isinstance(goal, GoFAR):
            for _ in range(self.cfg.disc_updates):
                add(goal.update_discriminator(goal_batch()))
        for _ in range(self.cfg.goal_updates):
            if isinstance(goal, AMLag):
                b = goal_batch()
                chain = goal_chaining_permutation(self.rng, b.o.shape[0]) if self.cfg.goal_chaining else None
                add(goal.update(b, chain))
            else:
                add(goal.update(goal_batch()))
        self.goal.update_targets()
        if self.recovery is not None:
            self.recovery.update_targets()
        return {k: float(v) / counts[k] for k, v in sums.items()}

    def _cycle_on_two_threads(
        self, goal_batch: Callable[[], Batch], recovery_batch: Callable[[], Batch]
    ) -> list[dict[str, Tensor]]:
        """RbSL's recovery and goal updates of one cycle on two threads; metrics in sequential order."""
        recovery, goal = self.recovery, self.goal
        assert recovery is not None and isinstance(goal, GoalPolicy)
        rec_batches = [recovery_batch() for _ in range(self.cfg.recovery_updates)]
        goal_batches = [goal_batch() for _ in range(self.cfg.goal_updates)]
        if self._side_pool is None:
            self._side_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rbsl-recovery")
        threads = torch.get_num_threads()

        def recovery_side() -> list[dict[str, Tensor]]:
            torch.set_num_threads(threads)  # a thread's OpenMP team size is its own
            return [recovery.update(b) for b in rec_batches]

        future = self._side_pool.submit(recovery_side)
        goal_metrics = [goal.update(b) for b in goal_batches]
        return [*future.result(), *goal_metrics]

    @torch.no_grad()
    def act(self, o: Tensor, g: Tensor, use_recovery: bool = True) -> Decision:
        """Actions for observations ``(B, D)`` and goals ``(B, 3)`` (eq. 5 for RbSL)."""
        a = self.goal.actor(o, g)
        if self.recovery is None:
            zeros = torch.zeros(o.shape[0])
            q_c = self.goal.q_c(o, g, a) if isinstance(self.goal, AMLag) else zeros
            return Decision(a, zeros.bool(), q_c)
        q_c = self.recovery.q_c(o, g, a)
        mask = switch(q_c, self.recovery.limit) if use_recovery else torch.zeros_like(q_c, dtype=torch.bool)
        return Decision(switched_action(a, self.recovery.actor(o, g), mask), mask, q_c)

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """Every optimiser by name."""
        opts = dict(self.goal.optimizers())
        if self.recovery is not None:
            opts.update(self.recovery.optimizers())
        return opts
