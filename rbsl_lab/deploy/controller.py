"""The exported policy in a control loop: ``Controller.act(obs, goal) -> (action, acted_by)``.

Imports numpy and onnxruntime only (no torch, no MuJoCo), so it runs on a robot's computer with
``pip install onnxruntime numpy`` and this file. It checks what it is fed against the graph's
metadata (written by :mod:`rbsl_lab.deploy.export`): the observation's size and finiteness, the
goal's, and, given a task name, that the graph was exported for that task::

    ctrl = Controller("policy.onnx", task="panda_push")
    action, acted_by = ctrl.act(obs, goal)      # (4,) float32 in [-1, 1]; "pi_g" or "pi_r"

``ctrl.observation_layout`` names every observation entry, in order, for whoever fills the
vector from sensors.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: The policy names ``acted_by`` takes (eq. 5: the goal policy, or the recovery policy).
POLICY_NAMES: tuple[str, str] = ("pi_g", "pi_r")

_FORMAT = "rbsl_lab.policy/1"


class ControllerError(ValueError):
    """Bad input to the controller, or a graph that is not an rbsl_lab policy for this task."""


class Controller:
    """Run an exported rbsl_lab policy graph with onnxruntime.

    Args:
        path: The ``.onnx`` file (``rbsl-lab export``).
        task: If given, the task the caller runs (``"panda_push"``, ...): a graph exported for
            another task raises :class:`ControllerError`.
        limit: Override of the graph's switching limit (Q_C's scale); ``None`` keeps the run's.
        threads: onnxruntime intra-op threads (1: predictable latency in a control loop).

    Attributes:
        meta: The graph's metadata (JSON values decoded).
        task: The task the graph was exported for.
        obs_dim: Observation size.
        observation_layout: Names of the observation entries, in order.
        limit: The switching limit in use (``None`` without a switch).
    """

    def __init__(self, path: str | Path, task: str | None = None, limit: float | None = None, threads: int = 1) -> None:
        import onnxruntime as ort

        path = Path(path)
        if not path.is_file():
            raise ControllerError(f"{path}: no such policy file")
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.log_severity_level = 3  # the overridable ``limit`` initializer draws a warning
        try:
            self._session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types for unreadable graphs
            raise ControllerError(f"{path}: not a readable ONNX graph ({type(exc).__name__})") from exc
        raw = self._session.get_modelmeta().custom_metadata_map
        if raw.get("format") != _FORMAT:
            raise ControllerError(f"{path}: not an rbsl_lab policy graph (metadata format {raw.get('format')!r})")
        self.meta: dict[str, Any] = {
            k: (
                v
                if k in ("format", "task", "env_id", "algo", "checkpoint", "q_c_form", "package_version")
                else json.loads(v)
            )
            for k, v in raw.items()
        }
        self.task: str = str(self.meta["task"])
        if task is not None and task != self.task:
            raise ControllerError(f"{path}: exported for task {self.task!r}, not {task!r}")
        self.obs_dim = int(self.meta["obs_dim"])
        self.observation_layout: tuple[str, ...] = tuple(self.meta["observation_layout"])
        # ``limit`` is an input with a default (an initializer): onnxruntime lists it apart.
        inputs = {i.name for i in self._session.get_inputs()}
        inputs |= {i.name for i in self._session.get_overridable_initializers()}
        self._has_limit = "limit" in inputs
        if limit is not None and not self._has_limit:
            raise ControllerError(f"{path}: a {self.meta['algo']} graph has no switch, so no limit to set")
        if limit is not None and not np.isfinite(limit):
            raise ControllerError(f"limit must be a finite number, got {limit}")
        self.limit: float | None = (
            (float(limit) if limit is not None else float(self.meta["limit"])) if self._has_limit else None
        )

    def _check(self, x: ArrayLike, size: int, what: str) -> NDArray[np.float32]:
        a = np.asarray(x, dtype=np.float32)
        if a.ndim not in (1, 2) or a.shape[-1] != size:
            raise ControllerError(f"{what} must have shape ({size},) or (B, {size}), got {a.shape}")
        if not np.isfinite(a).all():
            raise ControllerError(f"{what} holds non-finite values (NaN or inf)")
        return a

    def run(
        self, obs: ArrayLike, goal: ArrayLike
    ) -> tuple[NDArray[np.float32], NDArray[np.int64], NDArray[np.float32]]:
        """The raw graph outputs for a batch: actions ``(B, 4)``, acted_by ``(B,)`` (1: pi_r), Q_C ``(B,)``.

        Args:
            obs: Observations ``(B, obs_dim)`` (or one ``(obs_dim,)``).
            goal: Goals ``(B, 3)`` (or one ``(3,)``).
        """
        o = self._check(obs, self.obs_dim, "observation")
        g = self._check(goal, 3, "goal")
        o2, g2 = np.atleast_2d(o), np.atleast_2d(g)
        if o2.shape[0] != g2.shape[0]:
            raise ControllerError(f"{o2.shape[0]} observations but {g2.shape[0]} goals")
        feed: dict[str, Any] = {"observation": o2, "goal": g2}
        if self._has_limit:
            feed["limit"] = np.asarray(self.limit, dtype=np.float32)
        action, acted_by, q_c = self._session.run(["action", "acted_by", "q_c"], feed)
        return action, acted_by, q_c

    def act(self, obs: ArrayLike, goal: ArrayLike) -> tuple[NDArray[np.float32], str]:
        """One control step: the action ``(4,)`` in [-1, 1] and ``"pi_g"`` or ``"pi_r"`` (who acted).

        Args:
            obs: The observation ``(obs_dim,)``, laid out as :attr:`observation_layout`.
            goal: The desired goal ``(3,)``.

        Raises:
            ControllerError: for a wrong shape or a non-finite value.
        """
        o = self._check(obs, self.obs_dim, "observation")
        g = self._check(goal, 3, "goal")
        if o.ndim != 1 or g.ndim != 1:
            raise ControllerError("act takes one observation (obs_dim,) and one goal (3,); use run() for batches")
        action, acted_by, _ = self.run(o, g)
        return action[0], POLICY_NAMES[int(acted_by[0])]
