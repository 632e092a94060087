"""Batches of relabelled transitions drawn from an episode dataset.

The dataset's arrays become torch tensors once; a batch is a frozen dataclass of ``(B, ...)``
tensors. Sampling and relabelling (eq. 6) run in numpy on the indices only, so a batch costs a
few row gathers (``index_select`` on the arrays flattened to one row per step: the same values
as two-index gathers, at a fraction of their cost).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from rbsl_lab.algos.relabel import relabel, sample_transitions
from rbsl_lab.data.dataset import EpisodeDataset
from rbsl_lab.envs.tasks import SUCCESS_DISTANCE


@dataclass(frozen=True)
class Batch:
    """Transitions with two goal sets: the policy's (relabelled) and the critic's.

    Attributes:
        o: Observations ``(B, D)``.
        o2: Next observations ``(B, D)``.
        o0: The first observation of each transition's episode ``(B, D)`` (GoFAR's V(s_0)).
        ag: Achieved goals ``phi(s_t)`` ``(B, 3)``.
        u: Actions ``(B, 4)``.
        g: Policy goals ``(B, 3)`` (relabelled with probability ``relabel_prob``).
        r: Rewards for ``g`` ``(B,)``.
        offset: ``t' - t`` for relabelled goals, else 0 ``(B,)`` (with ``offset_all_rows``, the
            drawn ``t' - t`` on every row, as the release weights them).
        g_critic: Critic goals ``(B, 3)``: ``g``, except a share that keeps the original goal.
        r_critic: Rewards for ``g_critic`` ``(B,)``.
        critic_original: ``(B,)`` where ``g_critic`` is the original goal rather than ``g``;
            elsewhere ``g_critic`` must equal ``g`` (the goal update shares one target pass).
        c: Costs of the transitions ``(B,)`` (shaped where the source was shaped).
    """

    o: Tensor
    o2: Tensor
    o0: Tensor
    ag: Tensor
    u: Tensor
    g: Tensor
    r: Tensor
    offset: Tensor
    g_critic: Tensor
    r_critic: Tensor
    critic_original: Tensor
    c: Tensor


class TransitionSampler:
    """Draws :class:`Batch` es from one episode dataset.

    Args:
        ds: The episodes.
        costs: Per-step costs ``(N, T)`` to serve (e.g. shaped, eq. 12); default ``ds.c``.
        relabel_prob: Probability of relabelling the policy goal (eq. 6).
        critic_original_share: Share of critic samples that keep the original goal.
        unsafe_end_rule: Keep the goal of trajectories whose last state is unsafe (eq. 6).
        offset_all_rows: Serve ``t' - t`` as the offset of every row, relabelled or not (the
            release's eq. 7 weighting); default: 0 where the goal is the original one.
    """

    def __init__(
        self,
        ds: EpisodeDataset,
        costs: NDArray[np.float32] | None = None,
        relabel_prob: float = 1.0,
        critic_original_share: float = 0.2,
        unsafe_end_rule: bool = True,
        offset_all_rows: bool = False,
    ) -> None:
        self.n, self.horizon = ds.n_episodes, ds.horizon
        self.ag_np, self.g_np = ds.ag, ds.g
        self.o = torch.from_numpy(ds.o)
        self.u = torch.from_numpy(ds.u)
        self.ag = torch.from_numpy(ds.ag)
        self.g = torch.from_numpy(ds.g)
        self.c = torch.from_numpy(np.asarray(ds.c if costs is None else costs, dtype=np.float32))
        # one row per state (N * (T+1) rows) or per transition (N * T rows)
        self._o_rows = self.o.reshape(-1, self.o.shape[-1])
        self._ag_rows = self.ag.reshape(-1, 3)
        self._u_rows = self.u.reshape(-1, self.u.shape[-1])
        self._g_rows = self.g.reshape(-1, 3)
        self._c_rows = self.c.reshape(-1)
        self.relabel_prob = relabel_prob
        self.critic_original_share = critic_original_share
        # eq. 6's "s_T in the unsafe area": the last transition's cost is that of s_T
        self.unsafe_end = ds.c[:, -1] > 0.5 if unsafe_end_rule else None
        self.offset_all_rows = offset_all_rows

    def sample(self, rng: np.random.Generator, batch_size: int) -> Batch:
        """One batch of ``batch_size`` transitions."""
        ep, t = sample_transitions(rng, self.n, self.horizon, batch_size)
        rel = relabel(rng, self.ag_np, self.g_np, ep, t, self.relabel_prob, self.unsafe_end)
        keep_original = torch.from_numpy(rng.random(batch_size) < self.critic_original_share)
        state = torch.from_numpy(ep * (self.horizon + 1) + t)  # row of s_t among the N * (T+1) states
        step = torch.from_numpy(ep * self.horizon + t)  # row of transition t among the N * T
        g = torch.from_numpy(rel.goal)
        g_critic = torch.where(keep_original[:, None], self._g_rows.index_select(0, step), g)
        ag2 = self._ag_rows.index_select(0, state + 1)
        return Batch(
            o=self._o_rows.index_select(0, state),
            o2=self._o_rows.index_select(0, state + 1),
            o0=self._o_rows.index_select(0, state - torch.from_numpy(t)),
            ag=self._ag_rows.index_select(0, state),
            u=self._u_rows.index_select(0, step),
            g=g,
            r=reward(ag2, g),
            offset=torch.from_numpy(rel.t_future - t if self.offset_all_rows else rel.offset),
            g_critic=g_critic,
            r_critic=reward(ag2, g_critic),
            critic_original=keep_original,
            c=self._c_rows.index_select(0, step),
        )


def reward(achieved_next: Tensor, goal: Tensor) -> Tensor:
    """``1[||phi(s_{t+1}) - g|| < 0.05]`` for ``(B, 3)`` tensors -> ``(B,)`` float."""
    r: Tensor = (torch.linalg.vector_norm(achieved_next - goal, dim=-1) < SUCCESS_DISTANCE).float()
    return r
