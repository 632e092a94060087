"""Linear layers on oneDNN's float32 matrix products (``TrainConfig.onednn``, off by default).

torch's float32 ``nn.Linear`` on a CPU calls MKL's sgemm, and MKL picks its code path by CPU
vendor: on this project's AMD EPYC (Zen 5, AVX-512) it runs an AVX2 path, about 100 GFLOP/s per
core. oneDNN, which torch also ships (as MKL-DNN, for its bfloat16 and convolution kernels),
dispatches on the instruction set alone and runs AVX-512 there: 170-226 GFLOP/s on the layer
shapes of the tiny and paper networks (``benchmarks/gemm_kernels.py``, CPU time).

:func:`linear` is ``x @ w.T + b`` with the three products of a layer's forward and backward
(``y = x w^T + b``, ``dx = dy w``, ``dw = dy^T x``, ``db = sum dy``) on oneDNN, through
``torch.ops.mkldnn._linear_pointwise`` (oneDNN's linear kernel, a private op that torch's
compiler, Inductor, also calls for some CPU linears). It is the same float32 math, but oneDNN sums the
products in another order than MKL, so the last bits differ and so do trained runs (as between
two machine types; README "Same seed, same result: on one machine type"). That is why it is a
switch, off by default. Runs with it on are deterministic: the same seed gives the same floats.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor

from rbsl_lab.errors import InvalidOptionError


def available() -> bool:
    """Whether this torch build has oneDNN and its fused linear kernel."""
    return bool(torch.backends.mkldnn.is_available()) and hasattr(torch.ops.mkldnn, "_linear_pointwise")


def require() -> None:
    """Raise a one-line error when :func:`available` is false (a run asked for ``onednn=true``).

    Raises:
        InvalidOptionError: naming what is missing.
    """
    if not available():
        raise InvalidOptionError("onednn=true needs a torch build with oneDNN (MKL-DNN); this one has none")


def _product(a: Tensor, w: Tensor, bias: Tensor | None) -> Tensor:
    """``a @ w.T (+ bias)`` for ``a`` ``(M, K)``, ``w`` ``(N, K)`` (either may be a transposed view)."""
    out: Tensor = torch.ops.mkldnn._linear_pointwise(a, w, bias, "none", [], "")
    return out


class _Linear(torch.autograd.Function):
    """``y = x w^T + b`` whose forward and backward products all run on oneDNN."""

    @staticmethod
    def forward(ctx: Any, x: Tensor, w: Tensor, b: Tensor | None) -> Tensor:
        ctx.save_for_backward(x, w)
        return _product(x, w, b)

    @staticmethod
    def backward(ctx: Any, gy: Tensor) -> tuple[Tensor | None, Tensor | None, Tensor | None]:
        x, w = ctx.saved_tensors
        need_x, need_w, need_b = ctx.needs_input_grad
        gx = _product(gy, w.t(), None) if need_x else None  # dy w: (M, N) @ (N, K)
        gw = _product(gy.t(), x.t(), None) if need_w else None  # dy^T x: (N, M) @ (M, K)
        gb = gy.sum(0) if need_b else None  # False for a bias of None
        return gx, gw, gb


def linear(x: Tensor, weight: Tensor, bias: Tensor | None = None) -> Tensor:
    """``torch.nn.functional.linear`` on oneDNN's kernels, with gradients.

    Args:
        x: Inputs ``(..., K)`` (float32).
        weight: ``(N, K)``.
        bias: ``(N,)`` or None.

    Returns:
        ``(..., N)``: ``x @ weight.T + bias``, equal to ``F.linear``'s up to float32 rounding.
    """
    flat = x if x.dim() == 2 else x.reshape(-1, x.shape[-1])
    tracked = torch.is_grad_enabled() and (
        x.requires_grad or weight.requires_grad or (bias is not None and bias.requires_grad)
    )
    # no gradient wanted (target networks, the negative-action candidates): the kernel alone,
    # without the autograd function's bookkeeping
    out: Tensor = _Linear.apply(flat, weight, bias) if tracked else _product(flat, weight, bias)  # type: ignore[no-untyped-call]
    return out if x.dim() == 2 else out.reshape(*x.shape[:-1], weight.shape[0])
