"""float32 matrix products on this CPU: MKL (torch's default) against oneDNN, per layer shape.

    .venv/bin/python benchmarks/gemm_kernels.py [--rounds 5] [--seconds 0.5]

torch's float32 ``F.linear`` calls MKL's sgemm; ``rbsl_lab.algos.onednn`` (``--set onednn=true``)
calls oneDNN's kernel instead. MKL chooses its code path by CPU vendor (on AMD, AVX2), oneDNN by
instruction set (AVX-512 where the CPU has it). This prints both kernels' GFLOP/s on one thread
for the products of one linear layer of each size (forward ``x w^T``, and the backward's
``dy w`` and ``dy^T x``), alternating the two in rounds (CPU time, median), the CPU's
instruction sets, and the largest relative difference between the two results (zero would mean
the same floats).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch
from torch import Tensor

from rbsl_lab.algos import onednn

#: (label, M, K, N) of ``(M, K) @ (K, N)``: a 3 x 256 layer at batch 512 (the paper's size), the
#: negative-action candidates (10 per state of a 512 batch), a 3 x 128 layer at batch 256 (tiny),
#: each layer's backward products at the paper's size.
SHAPES = [
    ("paper forward x w^T", 512, 256, 256),
    ("paper candidates (10 x 512 rows)", 5120, 256, 256),
    ("paper backward dy w", 512, 256, 256),
    ("paper backward dy^T x", 256, 512, 256),
    ("paper first layer (41 inputs)", 512, 41, 256),
    ("tiny forward", 256, 128, 128),
]


def gflops(fn: Callable[[], Tensor], flop: float, seconds: float) -> float:
    """GFLOP/s of ``fn`` over at least ``seconds`` of CPU time."""
    for _ in range(3):
        fn()
    t0, n = time.process_time(), 0
    while time.process_time() - t0 < seconds:
        fn()
        n += 1
    return flop * n / (time.process_time() - t0) / 1e9


def isa() -> str:
    """The CPU's AVX-512 and AVX2 flags, from /proc/cpuinfo where it exists."""
    info = Path("/proc/cpuinfo")
    if not info.exists():
        return "unknown"
    flags = next(
        (line.split(":", 1)[1].split() for line in info.read_text().splitlines() if line.startswith("flags")), []
    )
    wanted = [f for f in flags if f in ("avx2", "avx512f", "avx512_bf16")]
    return ", ".join(wanted) or "none of avx2/avx512f"


def main() -> None:
    """Print each shape's GFLOP/s with MKL and with oneDNN, the ratio and the results' difference."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=0.5)
    args = ap.parse_args()
    onednn.require()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    print(f"one thread; CPU flags: {isa()}; {args.rounds} alternating rounds of {args.seconds} s CPU each")
    print(f"{'product':34s} {'M x K x N':>16s} {'MKL':>9s} {'oneDNN':>9s} {'ratio':>7s} {'max rel diff':>13s}")
    for label, m, k, n in SHAPES:
        a, w = torch.randn(m, k), torch.randn(n, k)  # a @ w.T, as F.linear computes it

        def mkl(a: Tensor = a, w: Tensor = w) -> Tensor:
            return torch.nn.functional.linear(a, w)

        def dnnl(a: Tensor = a, w: Tensor = w) -> Tensor:
            return onednn._product(a, w, None)

        ref = mkl()
        diff = float((dnnl() - ref).abs().max() / ref.abs().max())
        flop = 2.0 * m * k * n
        rates_m, rates_d = [], []
        for _ in range(args.rounds):
            rates_m.append(gflops(mkl, flop, args.seconds))
            rates_d.append(gflops(dnnl, flop, args.seconds))
        gm, gd = statistics.median(rates_m), statistics.median(rates_d)
        dims = f"{m} x {k} x {n}"
        print(f"{label:34s} {dims:>16s} {gm:8.1f}G {gd:8.1f}G {gd / gm:6.2f}x {diff:13.1e}")
    print("G: GFLOP/s (2 M K N per product); max rel diff: max |oneDNN - MKL| / max |MKL|")


if __name__ == "__main__":
    main()
