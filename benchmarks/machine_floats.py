"""Does this machine compute the same floats as the machine that made ``results/``? A fingerprint.

    .venv/bin/python benchmarks/machine_floats.py [--modes default,AVX2,COMPATIBLE]

Trains RbSL on ReachObstacle 0-1 at the tiny preset, seed 0, for 10 cycles (500 updates), in a
fresh process per mode, and prints the first logged training metrics (cycle 10) beside the same
line of the committed ``results/ablation_reach/default/rbsl_reach_0-1_s0/metrics.jsonl`` (made
on an earlier session's machine). Training is deterministic on one machine; across CPU types
the math libraries pick other kernels (MKL's sgemm on AMD against Intel, AVX2 against AVX-512),
the last bits differ from the first update, and 400 cycles of training grow that into
differences the size of a seed's (README "Same seed, same result: on one machine type").

Modes: ``default`` (MKL chooses), or a value of MKL's conditional numerical reproducibility
switch ``MKL_CBWR`` (``AVX2``, ``AVX512``, ``COMPATIBLE``, ...), which pins MKL's code path. Whether
a pinned mode makes two machine types agree can only be seen by running this on both.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "results" / "ablation_reach" / "default" / "rbsl_reach_0-1_s0" / "metrics.jsonl"
KEYS = ("loss/q_r", "loss/q_c", "loss/critic", "loss/actor")


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what ``platform`` says."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def first_line(mode: str) -> dict[str, float]:
    """Cycle 10's training metrics of the 10-cycle run under ``mode``."""
    env = dict(os.environ)
    env.pop("MKL_CBWR", None)
    if mode != "default":
        env["MKL_CBWR"] = mode
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [
            sys.executable, "-m", "rbsl_lab.cli", "train", "--algo", "rbsl", "--task", "reach", "--mix", "0-1",
            "--seed", "0", "--preset", "tiny", "--set", "cycles=10", "--set", "eval_every=10",
            "--set", "eval_episodes=2", "--set", "final_episodes=2", "--out", str(out),
        ]  # fmt: skip
        subprocess.run(cmd, env=env, check=True, capture_output=True)
        row = json.loads((out / "metrics.jsonl").read_text().splitlines()[0])
    return {k: float(row[k]) for k in KEYS}


def main() -> None:
    """Print the machine, then each mode's cycle-10 metrics against the committed ones."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--modes", default="default,AVX2,COMPATIBLE")
    args = ap.parse_args()
    import torch

    print(f"cpu: {cpu_model()}; torch {torch.__version__}, CPU capability {torch.backends.cpu.get_cpu_capability()}")
    ref_row = json.loads(REFERENCE.read_text().splitlines()[0])
    ref = {k: float(ref_row[k]) for k in KEYS}
    print(f"{'mode':12s} " + " ".join(f"{k:>22s}" for k in KEYS) + "  same as results/")
    print(f"{'results/':12s} " + " ".join(f"{ref[k]:22.17g}" for k in KEYS))
    for mode in args.modes.split(","):
        got = first_line(mode)
        same = all(got[k] == ref[k] for k in KEYS)
        print(f"{mode:12s} " + " ".join(f"{got[k]:22.17g}" for k in KEYS) + f"  {'yes' if same else 'no'}")
    print(f"results/: {REFERENCE.relative_to(ROOT)}, cycle 10 (10 cycles of 20 + 30 updates)")


if __name__ == "__main__":
    main()
