"""Export a run's policy to one ONNX graph: normalisation, pi_g, pi_r, Q_C and eq. 5's switch.

The graph (``rbsl-lab export RUN_DIR --format onnx --out policy.onnx``) is what a robot's control
loop runs, through :class:`rbsl_lab.deploy.Controller` or any ONNX runtime:

    inputs   observation (B, obs_dim) float32   the raw observation (the task's layout)
             goal        (B, 3) float32         the desired goal
             limit       () float32             RbSL only: l' on Q_C's scale, defaulting to the run's
    outputs  action      (B, 4) float32         in [-1, 1]
             acted_by    (B,) int64             0: pi_g acted, 1: pi_r acted (eq. 5)
             q_c         (B,) float32           Q_C(s, pi_g(s, g), g) (zeros without a cost critic)

Inside: the clipping and standardisation of :class:`rbsl_lab.algos.nets.Normalizer`, the goal
actor pi_g, and for RbSL the cost critic Q_C, the recovery actor pi_r and the switch
``Q_C(s, pi_g(s, g), g) > limit`` (:func:`rbsl_lab.algos.switching.switch`), all in float32, as
:meth:`rbsl_lab.algos.agent.Agent.act` computes them. ``limit`` is a graph input that is also an
initializer holding the run's value, so it may be left out (the run's limit) or overridden.

The file's metadata (``metadata_props``) names what the graph expects: ``task``, ``env_id``,
``obs_dim``, ``observation_layout`` (a JSON list of entry names,
:func:`rbsl_lab.envs.tasks.observation_layout`), ``goal_layout``, ``action_layout``, ``algo``,
the limit on both scales, the checkpoint and the package version. Uses torch, onnx and
onnxscript (the ``[deploy]`` extra); nothing in the core imports this module.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from rbsl_lab.algos.agent import Agent
from rbsl_lab.algos.config import TrainConfig
from rbsl_lab.envs.tasks import get_task, observation_layout
from rbsl_lab.errors import RbslError

#: Format tag of the exported graph's metadata.
FORMAT = "rbsl_lab.policy/1"
#: ONNX opset the graph is written with.
OPSET = 18
#: Use torch's dynamo exporter (torch 2.13's default; ~60 s for these small networks on a busy
#: 2-core machine) rather than the TorchScript one.
DYNAMO = False
#: Names of the graph's inputs and outputs.
INPUTS: tuple[str, ...] = ("observation", "goal", "limit")
OUTPUTS: tuple[str, ...] = ("action", "acted_by", "q_c")
#: What each action entry means (the fourth is the gripper; the Panda and Fetch Push ignore it).
ACTION_LAYOUT: tuple[str, ...] = ("d_grip.x", "d_grip.y", "d_grip.z", "gripper")


class ExportError(RbslError, ValueError):
    """A run that cannot be exported, or a missing export dependency."""


class SwitchedPolicy(nn.Module):
    """The agent's acting path as one module: ``(obs, goal, limit) -> (action, acted_by, q_c)``.

    Args:
        agent: A trained agent (its networks are shared, not copied).
    """

    def __init__(self, agent: Agent) -> None:
        super().__init__()
        self.actor = agent.goal.actor
        rec = agent.recovery
        self.has_switch = rec is not None
        if rec is not None:
            self.recovery_actor = rec.actor
            self.q_c = rec.q_c

    def forward(self, obs: Tensor, goal: Tensor, limit: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Eq. 5 for a batch: observations ``(B, D)``, goals ``(B, 3)``, limit ``()``.

        Returns:
            Actions ``(B, 4)``, which policy acted ``(B,)`` int64 (1: pi_r), Q_C ``(B,)``.
        """
        a_goal = self.actor(obs, goal)
        if not self.has_switch:
            zeros = obs[:, 0] * 0.0
            return a_goal, zeros.to(torch.int64), zeros
        q = self.q_c(obs, goal, a_goal)
        mask = q > limit
        action = torch.where(mask[:, None], self.recovery_actor(obs, goal), a_goal)
        return action, mask.to(torch.int64), q


def metadata(cfg: TrainConfig, checkpoint: str, cycle: int) -> dict[str, str]:
    """The graph's metadata (string values) for a run's config and checkpoint."""
    from rbsl_lab import __version__

    spec = get_task(cfg.task)
    meta: dict[str, Any] = {
        "format": FORMAT,
        "task": spec.name,
        "env_id": spec.env_id,
        "obs_dim": spec.obs_dim,
        "observation_layout": list(observation_layout(spec)),
        "goal_layout": ["goal.x", "goal.y", "goal.z"],
        "action_layout": list(ACTION_LAYOUT),
        "action_scale_m": 0.05,
        "algo": cfg.algo,
        "has_switch": cfg.algo == "rbsl",
        "checkpoint": checkpoint,
        "cycle": cycle,
        "package_version": __version__,
    }
    if cfg.algo == "rbsl":
        meta["limit"] = float(cfg.q_c_limit)
        meta["cost_limit_per_episode"] = float(cfg.cost_limit)
        meta["q_c_form"] = "absorbing" if cfg.qc_absorbing else "release"
    return {k: v if isinstance(v, str) else json.dumps(v) for k, v in meta.items()}


def export_onnx(agent: Agent, cfg: TrainConfig, out: Path, checkpoint: str = "latest", cycle: int = 0) -> Path:
    """Write the agent's acting path as an ONNX graph to ``out`` (atomically).

    Args:
        agent: The trained agent (put in eval mode here).
        cfg: Its run config (task, algorithm, limit).
        out: Output path (``.onnx``).
        checkpoint: Which checkpoint it came from (metadata).
        cycle: The checkpoint's cycle (metadata).

    Returns:
        ``out``.

    Raises:
        ExportError: if onnx or onnxscript is missing (install the ``[deploy]`` extra).
    """
    try:
        import onnx
    except ImportError as exc:  # pragma: no cover - the [deploy] extra is installed with --dev
        raise ExportError("ONNX export needs the [deploy] extra: pip install -e '.[deploy]'") from exc
    spec = get_task(cfg.task)
    module = SwitchedPolicy(agent).eval()
    limit_value = float(cfg.q_c_limit) if cfg.algo == "rbsl" else 0.0
    example = (torch.zeros(2, spec.obs_dim), torch.zeros(2, 3), torch.tensor(limit_value, dtype=torch.float32))
    batch = torch.export.Dim("batch", min=1)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        with torch.no_grad():
            if DYNAMO:
                program = torch.onnx.export(
                    module,
                    example,
                    input_names=list(INPUTS),
                    output_names=list(OUTPUTS),
                    opset_version=OPSET,
                    dynamo=True,
                    dynamic_shapes=({0: batch}, {0: batch}, {}),
                )
                assert program is not None
                model = program.model_proto
            else:
                torch.onnx.export(
                    module,
                    example,
                    str(tmp),
                    input_names=list(INPUTS),
                    output_names=list(OUTPUTS),
                    opset_version=OPSET,
                    dynamo=False,
                    dynamic_axes={"observation": {0: "batch"}, "goal": {0: "batch"}},
                )
                model = onnx.load(str(tmp))
        _limit_default(model, limit_value)
        for key, value in metadata(cfg, checkpoint, cycle).items():
            entry = model.metadata_props.add()
            entry.key, entry.value = key, value
        model.producer_name = "rbsl_lab"
        onnx.checker.check_model(model)
        onnx.save(model, str(tmp))
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out


def _limit_default(model: Any, value: float) -> None:
    """Give the ``limit`` input a default: an initializer of the same name (overridable by feeding it)."""
    import numpy as np
    from onnx import numpy_helper

    names = [i.name for i in model.graph.input]
    if "limit" not in names:  # no switch (a baseline): the exporter dropped the unused input
        return
    init = numpy_helper.from_array(np.asarray(value, dtype=np.float32), name="limit")
    model.graph.initializer.append(init)


def export_run(run_dir: Path, out: Path, which: str = "latest", limit: float | None = None) -> Path:
    """Export a run directory's checkpoint (``rbsl-lab export``).

    Args:
        run_dir: The run directory.
        out: Output ``.onnx`` path.
        which: ``"latest"`` or ``"best"``.
        limit: Override of the run's limit l (violations per episode) baked in as the default.

    Returns:
        ``out``.
    """
    from rbsl_lab.train import load_agent

    cfg, agent, cycle = load_agent(Path(run_dir), which, limit)
    return export_onnx(agent, cfg, Path(out), checkpoint=which, cycle=cycle)
