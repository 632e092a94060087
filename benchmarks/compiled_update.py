"""What ``torch.compile`` would buy: a critic update, eager against compiled, on one thread.

    .venv/bin/python benchmarks/compiled_update.py [--sizes tiny,budget,paper] [--rounds 5]
        [--seconds 1.5]

Issue 15 asks for faster updates with the same results. At the tiny size about half of an
update's time is outside the matrix products (README "Faster updates": ~380 small tensor
operations per RbSL update, each a few microseconds of dispatch), and fusing small operators is
what TorchInductor does: it generates C++ loops for the elementwise work between the products and
leaves the products to the same BLAS. So it is a candidate to measure before building.

This measures the critic update that every RbSL network repeats (``stacked_seeds.py``'s ``Apart``
with one seed: a target forward without gradient, a squared TD error, backward, fused Adam, a
Polyak step), two ways from the same weights on the same batches:

* ``eager``: as the library runs it;
* ``compiled``: the loss (target forward, online forward, TD error) under ``torch.compile``
  (Inductor's default mode; AOTAutograd compiles its backward too), the optimiser and Polyak step
  as before.

Rounds alternate the two ways in one process; the median of the per-round rates (CPU time of this
process) is printed, with the one-time compile cost and the largest difference between the two
ways' weights after 20 updates from the same start: a compiled path that is not bit-identical
would be a switch that changes results (issue 15's rule), not a default. Needs a C++ compiler
(Inductor's CPU backend).
"""

from __future__ import annotations

import argparse
import copy
import time
from collections.abc import Callable

import torch
from stacked_seeds import GAMMA, SIZES, alternate, apart_nets, batches, polyak
from torch import Tensor, nn

from rbsl_lab.heap import keep_freed_memory

Loss = Callable[[nn.Module, nn.Module, Tensor, Tensor, Tensor], Tensor]


def td_loss(net: nn.Module, target: nn.Module, x: Tensor, x2: Tensor, r: Tensor) -> Tensor:
    """The squared TD error of ``net`` on ``(B, in)`` inputs against ``target``'s bootstrapped value."""
    with torch.no_grad():
        y = r + GAMMA * target(x2)
    loss: Tensor = (net(x) - y).pow(2).mean()
    return loss


class Update:
    """One critic, its target and fused Adam; ``loss`` is :func:`td_loss` or a compiled copy of it."""

    def __init__(self, net: nn.Sequential, loss: Loss) -> None:
        self.net = copy.deepcopy(net)
        self.target = copy.deepcopy(net).requires_grad_(False)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=1e-3, fused=True)
        self.loss = loss

    def step(self, x: Tensor, x2: Tensor, r: Tensor) -> None:
        """One TD update on a batch ``(1, B, .)`` (``stacked_seeds.batches`` with one seed)."""
        loss = self.loss(self.net, self.target, x[0], x2[0], r[0])
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        polyak(self.target, self.net)


def main() -> None:
    """Print, per size, eager and compiled updates/s, their ratio, the compile time and max |dw|."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="tiny,budget,paper")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=1.5)
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    keep_freed_memory()  # as a training run does (rbsl_lab/heap.py)
    print(f"one thread, {args.rounds} alternating rounds of {args.seconds} s CPU each")
    print(f"{'size':8s} {'hidden':>6s} {'batch':>6s} {'eager':>10s} {'compiled':>10s} {'ratio':>7s}"
          f" {'compile':>8s} {'max |dw|':>10s}")  # fmt: skip
    for size in args.sizes.split(","):
        hidden, batch = SIZES[size]
        net = apart_nets(1, hidden)[0]
        data = batches(1, batch, 16)
        compiled_loss: Loss = torch.compile(td_loss)  # a fresh compile per size (new shapes)
        eager, compiled = Update(net, td_loss), Update(net, compiled_loss)
        eager.step(*data[0])
        t0 = time.perf_counter()
        compiled.step(*data[0])  # compiles the forward and its backward
        compile_s = time.perf_counter() - t0
        for i in (1, 2):  # warm up both: allocator, kernels
            eager.step(*data[i])
            compiled.step(*data[i])
        me, mc = alternate(eager, compiled, data, args.rounds, args.seconds, start=3)
        # the same number of steps on both, from the same start, for the weight comparison
        check_e, check_c = Update(net, td_loss), Update(net, compiled_loss)
        for i in range(20):
            check_e.step(*data[i % len(data)])
            check_c.step(*data[i % len(data)])
        pairs = zip(check_e.net.parameters(), check_c.net.parameters(), strict=True)
        dw = max((a - c).abs().max().item() for a, c in pairs)
        print(f"{size:8s} {hidden:6d} {batch:6d} {me:8.1f}/s {mc:8.1f}/s {mc / me:6.2f}x {compile_s:7.1f}s {dw:10.2e}")
    print("updates/s: one critic update; compile: the first compiled step's wall time; "
          "max |dw|: after 20 updates from the same start")  # fmt: skip


if __name__ == "__main__":
    main()
