"""Deployment: an exported policy graph and the controller that runs it.

* :mod:`rbsl_lab.deploy.export` (torch, onnx, onnxscript): ``rbsl-lab export RUN_DIR --format
  onnx --out policy.onnx`` writes one ONNX graph with the observation normalisation, pi_g, pi_r,
  Q_C and eq. 5's switch.
* :class:`Controller` (numpy and onnxruntime only, no torch): ``act(obs, goal) -> (action,
  acted_by)`` for a control loop, with input checks against the graph's metadata.

Both need the ``[deploy]`` extra; importing this package imports neither onnxruntime nor torch
(the controller's module loads on first use).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rbsl_lab.deploy.controller import Controller, ControllerError

__all__ = ["Controller", "ControllerError"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from rbsl_lab.deploy import controller

        return getattr(controller, name)
    raise AttributeError(f"module 'rbsl_lab.deploy' has no attribute {name!r}")
