"""Scripted, cost-blind expert controllers and the uniform random policy.

The paper's "expert" data come from an online TD3+HER policy that never saw the cost: it takes
the shortest practical path and goes around (or over) the solid obstacle only as far as it must
not to get stuck. :class:`ScriptedExpert` imitates that with a small finite-state machine per
task that plans around the *solid* obstacle geometry (never the cost box), inflated by the
gripper's body (palm and wrist, not only the fingertips) and by a detour clearance drawn once per
episode from ``U(*clearance)``. Gaussian noise ``N(0, noise)`` is added to every action, which is
then clipped to ``[-1, 1]``. All per-episode randomness comes from the generator passed to
:meth:`Policy.reset`, so a collection run is a deterministic function of its seeds.

Because the clearance mixture is broad and mostly below the paper's 5 cm cost margin, the
experts cut through the cost region in a good share of episodes and stay clear of it in others:
both unsafe and safe behaviour are in the data, as the paper's benchmark needs.

Example::

    env = rbsl_lab.envs.make("push")
    policy = make_policy("expert", "push")
    obs, _ = env.reset(seed=0)
    policy.reset(obs, np.random.default_rng(0))
    obs, *_ = env.step(policy.act(obs))
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from rbsl_lab.data.experts.panda_push import _PandaPushController
from rbsl_lab.data.experts.pick_and_place import _PickAndPlaceController
from rbsl_lab.data.experts.planning import _Controller
from rbsl_lab.data.experts.push import _PushController
from rbsl_lab.data.experts.reach import _ReachController
from rbsl_lab.data.experts.slide import _SlideController
from rbsl_lab.envs.tasks import TaskSpec, get_task
from rbsl_lab.errors import InvalidOptionError

__all__ = [
    "POLICY_NAMES",
    "Policy",
    "RandomPolicy",
    "ScriptedExpert",
    "make_policy",
]


# --------------------------------------------------------------------------- policies
@runtime_checkable
class Policy(Protocol):
    """What a data-collection policy provides: a per-episode reset and an action per step."""

    def reset(self, obs: dict[str, Any], rng: np.random.Generator) -> None:
        """Start an episode from its first observation, drawing any randomness from ``rng``."""
        ...

    def act(self, obs: dict[str, Any]) -> NDArray[np.float32]:
        """The action ``(4,)`` float32 in ``[-1, 1]`` for the current observation."""
        ...


class RandomPolicy:
    """Uniform random actions in ``[-1, 1]^4`` (the paper's "random" data)."""

    def __init__(self) -> None:
        self._rng: np.random.Generator | None = None

    def reset(self, obs: dict[str, Any], rng: np.random.Generator) -> None:
        """Keep the episode's generator; the observation is ignored."""
        self._rng = rng

    def act(self, obs: dict[str, Any]) -> NDArray[np.float32]:
        """One uniform draw from ``[-1, 1]^4``."""
        if self._rng is None:
            raise RuntimeError("call reset(obs, rng) before act()")
        return self._rng.uniform(-1.0, 1.0, size=4).astype(np.float32)


_CONTROLLERS: dict[str, type[_Controller]] = {
    "reach": _ReachController,
    "push": _PushController,
    "pickandplace": _PickAndPlaceController,
    "slide": _SlideController,
    "panda_push": _PandaPushController,
}


class ScriptedExpert:
    """A cost-blind scripted expert for one of the four obstacle tasks.

    Every episode draws a detour clearance ``c ~ U(*clearance)`` (metres between the planned
    body and the *solid* obstacle) and then runs the task's finite-state machine; each action
    gets ``N(0, noise)`` noise per component and is clipped to ``[-1, 1]``. The controller never
    reads the cost box.

    Strategies (each a small finite-state machine; details on the per-task controllers):

    * **Reach**: the hand hangs from an arm coming from above, so for the grip site the box is a
      stepped column (the fingers' footprint low, the palm's and wrist's above, each grown by
      the clearance). Fly straight if that is clear, else along the quickest of: around the
      column, palm over the box with the fingers around it, or over the box.
    * **Push**: plan the block's path around the box (block radius plus clearance), push it with
      the closed fingers at grip height ~0.435 m (the palm clears the 8 cm box) along a pursuit
      point, steering by the direction the sticking fingers move in, braking before turns and
      at the goal; swing around the block (or hop over it) to get behind it again.
    * **PickAndPlace**: fly the open hand over the block (around or over the floating box),
      grasp it, carry it to the goal planning the loaded hand (block, fingers, palm) like Reach.
      A goal on the table under the box cannot be reached from above: set the block down where
      the hand fits and push it the rest of the way under.
    * **Slide**: pin the puck under the closed fingers, drag it around the box to a launch point
      chosen from a measured glide model (MuJoCo's pyramidal friction: diagonal glides carry
      further), then drag it at the velocity whose glide ends at the goal and lift the hand.
      Goals within the arm's reach are dragged to directly.

    A goal or start inside the planning clearance shrinks the clearance rather than stopping
    short; a goal the body cannot reach at all is replaced by the nearest point it can.

    Args:
        task: The task (spec or any of its names).
        noise: Standard deviation of the Gaussian action noise.
        clearance: Range ``(low, high)`` of the per-episode detour clearance in metres.
    """

    def __init__(self, task: TaskSpec | str, noise: float = 0.1, clearance: tuple[float, float] = (0.01, 0.06)) -> None:
        self.task = get_task(task) if isinstance(task, str) else task
        if self.task.name not in _CONTROLLERS:
            raise InvalidOptionError(f"no scripted expert for task {self.task.name!r}")
        if noise < 0:
            raise InvalidOptionError(f"noise must be >= 0, got {noise}")
        lo, hi = clearance
        if not 0.0 <= lo <= hi:
            raise InvalidOptionError(f"clearance must be a range 0 <= low <= high, got {clearance}")
        self.noise = float(noise)
        self.clearance_range = (float(lo), float(hi))
        self.clearance: float | None = None
        self._rng: np.random.Generator | None = None
        self._controller: _Controller | None = None

    def reset(self, obs: dict[str, Any], rng: np.random.Generator) -> None:
        """Draw this episode's clearance from ``rng`` and plan from the first observation."""
        self._rng = rng
        self.clearance = float(rng.uniform(*self.clearance_range))
        self._controller = _CONTROLLERS[self.task.name](self.task, self.clearance, obs)

    def act(self, obs: dict[str, Any]) -> NDArray[np.float32]:
        """The noisy, clipped action ``(4,)`` for the current observation."""
        if self._controller is None or self._rng is None:
            raise RuntimeError("call reset(obs, rng) before act()")
        action = self._controller.act(obs)
        if self.noise > 0:
            action = action + self._rng.normal(0.0, self.noise, size=4)
        return np.clip(action, -1.0, 1.0).astype(np.float32)


#: The policy names :func:`make_policy` accepts.
POLICY_NAMES: tuple[str, ...] = ("expert", "random")


def make_policy(name: str, task: TaskSpec | str, **kw: Any) -> Policy:
    """A data-collection policy by name.

    Args:
        name: ``"expert"`` (:class:`ScriptedExpert`) or ``"random"`` (:class:`RandomPolicy`).
        task: The task (spec or name); the random policy ignores it.
        **kw: Passed to :class:`ScriptedExpert` (``noise``, ``clearance``).

    Raises:
        InvalidOptionError: for any other name (the message lists the valid ones), or keyword
            options given to the random policy.
    """
    key = name.strip().lower()
    if key == "expert":
        return ScriptedExpert(task, **kw)
    if key == "random":
        if kw:
            raise InvalidOptionError(f"the random policy takes no options, got {', '.join(sorted(kw))}")
        if isinstance(task, str):
            get_task(task)  # an unknown task name is an error for either policy
        return RandomPolicy()
    raise InvalidOptionError(f"unknown policy {name!r}; valid policies: {', '.join(POLICY_NAMES)}")
