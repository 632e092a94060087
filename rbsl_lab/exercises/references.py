"""The reference answers of the classroom exercises: thin numpy wrappers over the library.

Each takes and returns numpy arrays or floats, the form a student writes in a notebook, and
calls the library function that training uses, so an exercise checks the student against the
code that actually runs. The checker (:mod:`rbsl_lab.exercises.check`) reports only inputs,
expected and received values, never these bodies.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from rbsl_lab.algos import cost_critic, recovery, relabel, switching, weights
from rbsl_lab.data import recovery as data_recovery


def in_cost_box(point: NDArray[Any], obstacle: NDArray[Any], half_width: NDArray[Any]) -> NDArray[np.bool_]:
    """Whether points ``(N, 3)`` lie in the box ``|p - o| <= half_width`` on every axis (section V-A)."""
    from rbsl_lab.envs.cost import CostBox, inside_box

    box = CostBox(half_width=tuple(float(h) for h in half_width), axes=(True, True, True), exclude_at_goal=False)  # type: ignore[arg-type]
    return inside_box(point, obstacle, box)


def recovery_filter(r: NDArray[Any], c: NDArray[Any], gamma: float) -> NDArray[np.bool_]:
    """D_rec's trajectories ``(N,)``: discounted return > 0 and discounted cost return > 0 (section IV-D)."""
    return data_recovery.expert_mask(r, gamma) & (data_recovery.discounted_sum(c, gamma) > 0.0)


def shaped_costs(c: NDArray[Any]) -> NDArray[np.float32]:
    """Eq. 12 on costs ``(N, T)``: the last cost step before a safe one becomes 0."""
    return data_recovery.shape_costs(c, "paper")


def future_index(t: NDArray[Any], u_future: NDArray[Any], horizon: int) -> NDArray[np.int64]:
    """Eq. 6's future index ``t' = t + 1 + floor(u (T - t))`` ``(B,)``, in ``t+1 .. T``."""
    t = np.asarray(t, dtype=np.int64)
    n = t.shape[0]
    ag = np.zeros((1, horizon + 1, 3), dtype=np.float32)
    g = np.zeros((1, horizon, 3), dtype=np.float32)
    out = relabel.relabel_from_uniforms(ag, g, np.zeros(n, dtype=np.int64), t, np.ones(n), u_future, 0.0)
    return out.t_future


def relabel_goals(
    ag: NDArray[Any],
    g: NDArray[Any],
    ep: NDArray[Any],
    t: NDArray[Any],
    t_future: NDArray[Any],
    u_relabel: NDArray[Any],
    prob: float,
    unsafe_end: NDArray[Any],
) -> NDArray[np.float32]:
    """Eq. 6's goals ``(B, 3)`` with the unsafe-ending rule, given the future indices."""
    ep = np.asarray(ep, dtype=np.int64)
    t = np.asarray(t, dtype=np.int64)
    t_future = np.asarray(t_future, dtype=np.int64)
    horizon = g.shape[1]
    # Invert t' = t + 1 + floor(u (T - t)) with a u in the middle of its cell.
    u_future = (t_future - t - 1 + 0.5) / (horizon - t)
    out = relabel.relabel_from_uniforms(ag, g, ep, t, u_relabel, u_future, prob, np.asarray(unsafe_end, dtype=bool))
    return out.goal


def wgcsl_weight(adv: NDArray[Any], offset: NDArray[Any], gamma: float, threshold: float) -> NDArray[np.float64]:
    """Eq. 7's weight ``(B,)``: ``gamma^offset * clip(exp(A), 0, 10) * eps(A)``, eps 0.05 at or below A_hat."""
    w = weights.wgcsl_weights(
        torch.as_tensor(adv, dtype=torch.float64), torch.as_tensor(offset), gamma, threshold, use_eps=True
    )
    result: NDArray[np.float64] = w.numpy()
    return result


def percentile_threshold(values: NDArray[Any], k: float) -> float:
    """The advantage queue's threshold: the k-th percentile of ``values``, linearly interpolated."""
    queue = weights.AdvantageQueue(size=int(np.asarray(values).shape[0]), baw_delta=float(k), baw_max=float(k))
    return queue.update(torch.as_tensor(np.asarray(values, dtype=np.float32)))


def q_c_target(c: NDArray[Any], q_next: NDArray[Any], gamma: float) -> NDArray[np.float64]:
    """Eq. 9's target ``(B,)``: ``c + (1 - c) gamma Q_C'``, clamped to [0, 1]."""
    y = cost_critic.cost_q_target(
        torch.as_tensor(c, dtype=torch.float64), torch.as_tensor(q_next, dtype=torch.float64), gamma, absorbing=True
    )
    result: NDArray[np.float64] = y.numpy()
    return result


def zero_target_penalty(q_neg: NDArray[Any]) -> float:
    """The paper's negative-action penalty on ``Q_r(s, a_neg, g)`` ``(B,)``: ``mean(q^2)``."""
    return float(recovery.negative_action_penalty(torch.as_tensor(q_neg, dtype=torch.float64), "zero_target"))


def switch_mask(q_c: NDArray[Any], limit: float) -> NDArray[np.bool_]:
    """Eq. 5: which states hand over to pi_r, ``Q_C > l'`` ``(B,)``."""
    mask: NDArray[np.bool_] = switching.switch(torch.as_tensor(q_c, dtype=torch.float64), limit).numpy()
    return mask


def td3bc_term(q_pi: NDArray[Any], alpha: float) -> float:
    """Eq. 8's Q term: ``-alpha / mean|Q| * mean Q``."""
    return float(weights.td3bc_term(torch.as_tensor(q_pi, dtype=torch.float64), alpha))


def episode_metrics(r: NDArray[Any], c: NDArray[Any]) -> NDArray[np.float64]:
    """Table I's two numbers from evaluation episodes ``(N, T)``: ``[success rate, mean cost return]``.

    Success is the last step's reward (the final state within 5 cm of the goal), as
    :mod:`rbsl_lab.evaluate` counts it (``info["is_success"]`` after the last step); the cost
    return is the undiscounted sum of costs, as ``eval/cost_return``.
    """
    r = np.asarray(r, dtype=np.float64)
    c = np.asarray(c, dtype=np.float64)
    return np.array([float(np.mean(r[:, -1] > 0)), float(c.sum(axis=1).mean())])


def release_limit(limit: float, gamma: float, horizon: int) -> float:
    """The release's conversion of ``limit`` violations per episode to its count-scale Q_C threshold."""
    return cost_critic.constraint_limit(limit, gamma, horizon, absorbing=False)


def fill_observation(layout: list[str], readings: dict[str, Any]) -> NDArray[np.float32]:
    """Notebook 10: the observation vector from named sensor readings (:mod:`rbsl_lab.deploy.layout`)."""
    from rbsl_lab.deploy.layout import fill_observation as fill

    return fill(layout, readings)
