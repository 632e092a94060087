"""What stacking seeds into one batched model would buy: a critic update, S seeds apart vs stacked.

    .venv/bin/python benchmarks/stacked_seeds.py [--sizes tiny,budget,paper] [--seeds 3]
        [--rounds 5] [--seconds 1.5] [--profile]

Issue 15 lists "several seeds of one cell stacked into one batched model" as a candidate to
measure before building. Stacking does not change the floating-point work; it divides the
number of tensor operations (and their per-call overhead: dispatch, autograd bookkeeping,
allocation) by S. So it should pay where an update is overhead-bound and not where it is
bound by the matrix products. The prediction, from torch.profiler's split of an RbSL update
(README "Faster updates": products are a third of a tiny update's time and most of a paper-size
one's): ~1.8x at tiny for S = 3, less at the learning budget, ~1.1x at paper.

This measures the pattern every RbSL network repeats, on one thread: a Q network (3 hidden ReLU
layers) on ``[obs, goal, action]`` of a Push batch, its target network's forward without
gradient, a squared TD error, backward, fused Adam, and a Polyak update of the target. Two ways:

* ``apart``: S independent ``nn.Sequential`` networks with their own Adam (what S runs do);
* ``stacked``: one network whose layers hold S weight matrices ``(S, in, out)`` and run as
  ``torch.baddbmm`` on inputs ``(S, B, in)``, one fused Adam over the stacked parameters.

Both start from the same weights and see the same batches. Rounds alternate the two ways in one
process and the median of the per-round rates is printed (CPU time of this process, so a busy
machine inflates both alike; glibc's heap kept as in training), with the largest difference
between the two ways' weights after 20 updates from the same start (``bmm`` and ``mm`` may sum
in other orders, which would make a stacked run a switch that changes the floats, not a
bit-identical path).

It then times, on the tiny critic's parameters, ``torch.optim.Adam(fused=True).step()`` against
the two calls that step makes (``torch._foreach_add_`` on the step counts, ``torch._fused_adam_``),
to see what the optimiser's Python bookkeeping costs per step: the other overhead one could
remove without stacking, bit-identically (the same kernel on the same tensors). ``--profile``
adds torch.profiler's table of one seed's tiny critic update (100 updates): the share of its
CPU time in the matrix products (``aten::mm``, ``aten::addmm``), which stacking cannot divide.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Protocol

import torch
from torch import Tensor, nn

from rbsl_lab.heap import keep_freed_memory

OBS, GOAL, ACT = 25, 3, 4  # PushObstacle's observation, goal and action sizes
SIZES = {"tiny": (128, 256), "budget": (256, 256), "paper": (256, 512)}  # (hidden, batch)
GAMMA, POLYAK = 0.98, 0.95


def apart_nets(seeds: int, hidden: int) -> list[nn.Sequential]:
    """S plain 3-hidden-layer critics, Xavier-initialised from one generator."""
    nets = []
    for _ in range(seeds):
        dims = [OBS + GOAL + ACT, hidden, hidden, hidden, 1]
        mods: list[nn.Module] = []
        for i in range(4):
            lin = nn.Linear(dims[i], dims[i + 1])
            nn.init.xavier_uniform_(lin.weight)
            nn.init.zeros_(lin.bias)
            mods.append(lin)
            if i < 3:
                mods.append(nn.ReLU(inplace=True))
        nets.append(nn.Sequential(*mods))
    return nets


class Stacked(nn.Module):
    """S critics in one module: weights ``(S, in, out)``, biases ``(S, 1, out)``."""

    def __init__(self, nets: list[nn.Sequential]) -> None:
        super().__init__()
        lins = [[m for m in n if isinstance(m, nn.Linear)] for n in nets]
        self.weights = nn.ParameterList(
            nn.Parameter(torch.stack([ls[i].weight.detach().t() for ls in lins]).contiguous()) for i in range(4)
        )
        self.biases = nn.ParameterList(
            nn.Parameter(torch.stack([ls[i].bias.detach()[None] for ls in lins]).contiguous()) for i in range(4)
        )

    def forward(self, x: Tensor) -> Tensor:
        """``(S, B, in)`` to ``(S, B, 1)``."""
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(b, x, w)
            if i < 3:
                x = torch.relu_(x)
        return x


def polyak(target: nn.Module, online: nn.Module) -> None:
    """``target <- POLYAK * target + (1 - POLYAK) * online``, one foreach call."""
    with torch.no_grad():
        t: list[Tensor] = list(target.parameters())
        o: list[Tensor] = list(online.parameters())
        torch._foreach_lerp_(t, o, 1.0 - POLYAK)


def batches(seeds: int, batch: int, n: int) -> list[tuple[Tensor, Tensor, Tensor]]:
    """``n`` batches of (input, next input, reward), each ``(S, B, .)``."""
    g = torch.Generator().manual_seed(0)
    d = OBS + GOAL + ACT
    return [
        (torch.randn(seeds, batch, d, generator=g), torch.randn(seeds, batch, d, generator=g),
         -torch.rand(seeds, batch, 1, generator=g))
        for _ in range(n)
    ]  # fmt: skip


class Apart:
    """S critics, one update each per step."""

    def __init__(self, nets: list[nn.Sequential]) -> None:
        import copy

        self.nets = [copy.deepcopy(n) for n in nets]
        self.targets = [copy.deepcopy(n).requires_grad_(False) for n in nets]
        self.opts = [torch.optim.Adam(n.parameters(), lr=1e-3, fused=True) for n in self.nets]

    def step(self, x: Tensor, x2: Tensor, r: Tensor) -> None:
        """One TD update of each seed's critic on its slice of ``(S, B, .)``."""
        for s, (net, tgt, opt) in enumerate(zip(self.nets, self.targets, self.opts, strict=True)):
            with torch.no_grad():
                y = r[s] + GAMMA * tgt(x2[s])
            loss = (net(x[s]) - y).pow(2).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            polyak(tgt, net)

    def weights(self) -> list[Tensor]:
        """Each layer's weights, stacked over seeds as ``Stacked`` holds them: ``(S, in, out)``."""
        lins = [[m for m in n if isinstance(m, nn.Linear)] for n in self.nets]
        return [torch.stack([ls[i].weight.t() for ls in lins]) for i in range(4)]


class StackedUpdate:
    """The same S critics stacked: one update for all of them per step."""

    def __init__(self, nets: list[nn.Sequential]) -> None:
        import copy

        self.net = Stacked(nets)
        self.target = copy.deepcopy(self.net).requires_grad_(False)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=1e-3, fused=True)

    def step(self, x: Tensor, x2: Tensor, r: Tensor) -> None:
        """One TD update of all the seeds' critics at once on ``(S, B, .)``."""
        with torch.no_grad():
            y = r + GAMMA * self.target(x2)
        # the mean over each seed's batch, summed over seeds: every seed's gradient is its own loss's
        loss = (self.net(x) - y).pow(2).mean(dim=(1, 2)).sum()
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        self.opt.step()
        polyak(self.target, self.net)

    def weights(self) -> list[Tensor]:
        """Each layer's weights ``(S, in, out)``."""
        return [w.detach() for w in self.net.weights]


Batch = tuple[Tensor, Tensor, Tensor]


class Stepper(Protocol):
    """Anything that makes one update on a batch ``(S, B, .)`` (``Apart``, ``StackedUpdate``...)."""

    def step(self, x: Tensor, x2: Tensor, r: Tensor) -> None:
        """One update."""


def rate(way: Stepper, data: list[Batch], seconds: float, start: int) -> tuple[float, int]:
    """Seed-updates per CPU second over at least ``seconds``, and the next batch index."""
    seeds = data[0][0].shape[0]
    t0, i = time.process_time(), start
    while time.process_time() - t0 < seconds:
        way.step(*data[i % len(data)])
        i += 1
    return seeds * (i - start) / (time.process_time() - t0), i


def alternate(
    a: Stepper, b: Stepper, data: list[Batch], rounds: int, seconds: float, start: int
) -> tuple[float, float]:
    """The median seed-updates/s of ``a`` and of ``b`` over ``rounds`` rounds that alternate them."""
    ia = ib = start
    rates_a, rates_b = [], []
    for _ in range(rounds):
        ra, ia = rate(a, data, seconds, ia)
        rb, ib = rate(b, data, seconds, ib)
        rates_a.append(ra)
        rates_b.append(rb)
    return statistics.median(rates_a), statistics.median(rates_b)


def main() -> None:
    """Print, per size, both ways' seed-updates/s and their ratio."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="tiny,budget,paper")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=1.5)
    ap.add_argument("--profile", action="store_true", help="also profile one seed's tiny critic update")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    keep_freed_memory()  # as a training run does (rbsl_lab/heap.py)
    print(f"one thread, S = {args.seeds} seeds, {args.rounds} alternating rounds of {args.seconds} s CPU each")
    print(f"{'size':8s} {'hidden':>6s} {'batch':>6s} {'apart':>12s} {'stacked':>12s} {'ratio':>7s} {'max |dw|':>10s}")
    for size in args.sizes.split(","):
        hidden, batch = SIZES[size]
        nets = apart_nets(args.seeds, hidden)
        apart, stacked = Apart(nets), StackedUpdate(nets)
        data = batches(args.seeds, batch, 16)
        for i in range(3):  # warm up both: allocator, kernels
            apart.step(*data[i])
            stacked.step(*data[i])
        ma, ms = alternate(apart, stacked, data, args.rounds, args.seconds, start=3)
        # the same number of steps on both, from the same start, for the weight comparison
        check_a, check_s = Apart(nets), StackedUpdate(nets)
        for i in range(20):
            check_a.step(*data[i % len(data)])
            check_s.step(*data[i % len(data)])
        dw = max((a - s).abs().max().item() for a, s in zip(check_a.weights(), check_s.weights(), strict=True))
        print(f"{size:8s} {hidden:6d} {batch:6d} {ma:10.1f}/s {ms:10.1f}/s {ms / ma:6.2f}x {dw:10.2e}")
    print("seed-updates/s: one critic update of one seed; max |dw|: after 20 updates from the same start")
    step, direct = adam_overhead(SIZES["tiny"][0])
    print(f"tiny critic's Adam: step() {step:.0f} us, its two kernel calls alone {direct:.0f} us (median of 5 x 1000)")
    if args.profile:
        profile_tiny()


def profile_tiny() -> None:
    """torch.profiler's top operators of 100 tiny critic updates of one seed, and the products' share."""
    from torch.profiler import ProfilerActivity, profile

    hidden, batch = SIZES["tiny"]
    way = Apart(apart_nets(1, hidden))
    data = batches(1, batch, 16)
    for i in range(20):
        way.step(*data[i % len(data)])
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for i in range(100):
            way.step(*data[i % len(data)])
    events = prof.key_averages()
    print(events.table(sort_by="self_cpu_time_total", row_limit=10))
    total = sum(e.self_cpu_time_total for e in events)
    products = sum(e.self_cpu_time_total for e in events if e.key in ("aten::mm", "aten::addmm"))
    print(f"matrix products (aten::mm, aten::addmm): {100 * products / total:.0f} % of the update's CPU time")


def adam_overhead(hidden: int) -> tuple[float, float]:
    """Microseconds per ``Adam(fused=True).step()`` and per direct call of the kernels it runs."""
    net = apart_nets(1, hidden)[0]
    opt = torch.optim.Adam(net.parameters(), lr=1e-3, fused=True)
    net(torch.randn(256, OBS + GOAL + ACT)).pow(2).mean().backward()
    opt.step()  # creates the state
    params: list[Tensor] = list(net.parameters())
    state = [opt.state[p] for p in params]
    grads = [p.grad for p in params if p.grad is not None]
    steps, avgs, sqs = ([s[k] for s in state] for k in ("step", "exp_avg", "exp_avg_sq"))

    def kernels() -> None:
        torch._foreach_add_(steps, 1)
        torch._fused_adam_(
            params, grads, avgs, sqs, [], steps, amsgrad=False, lr=1e-3, beta1=0.9, beta2=0.999,
            weight_decay=0.0, eps=1e-8, maximize=False, grad_scale=None, found_inf=None,
        )  # fmt: skip

    def per_call(fn: object, n: int = 1000) -> float:
        t0 = time.perf_counter()
        for _ in range(n):
            fn()  # type: ignore[operator]
        return (time.perf_counter() - t0) / n * 1e6

    rounds = [(per_call(opt.step), per_call(kernels)) for _ in range(5)]
    return statistics.median(r[0] for r in rounds), statistics.median(r[1] for r in rounds)


if __name__ == "__main__":
    main()
