"""``rbsl-lab export``: a run's policy as one ONNX graph for a robot's control loop."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rbsl_lab.cli.common import Subparsers


def _cmd_export(args: argparse.Namespace) -> int:
    from rbsl_lab.algos.config import check_cost_limit
    from rbsl_lab.errors import InvalidOptionError
    from rbsl_lab.runs import RunDirError

    run_dir, out = Path(args.run_dir), Path(args.out)
    if not (run_dir / "config.json").is_file():
        raise RunDirError(f"{run_dir}: not a run directory (no config.json)")
    if out.suffix != ".onnx":
        raise InvalidOptionError(f"--out must end in .onnx, got {out}")
    if out.exists() and not args.force:
        raise InvalidOptionError(f"{out} exists (use --force to overwrite it)")
    if out.parent.exists() and not out.parent.is_dir():
        raise InvalidOptionError(f"{out.parent} is not a folder")
    if args.limit is not None:
        check_cost_limit(args.limit)
    try:
        from rbsl_lab.deploy.export import export_run
    except ImportError as exc:
        raise InvalidOptionError(f"export needs the [deploy] extra (pip install -e '.[deploy]'): {exc}") from None
    export_run(run_dir, out, args.which, args.limit)
    from rbsl_lab.deploy.controller import Controller

    ctrl = Controller(out)
    switch = f", switch at Q_C > {ctrl.limit:.4f}" if ctrl.limit is not None else ", no switch"
    print(f"wrote {out} ({out.stat().st_size / 1e3:.0f} kB): {ctrl.meta['algo']} on {ctrl.task}{switch}")
    return 0


def register(sub: Subparsers) -> None:
    """Add ``export``."""
    p = sub.add_parser(
        "export",
        help="write a run's policy (normalisation, pi_g, pi_r, Q_C and the eq. 5 switch) as one ONNX graph",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (rbsl-lab train --out)")
    p.add_argument("--format", choices=("onnx",), default="onnx", help="graph format (onnx)")
    p.add_argument("--out", required=True, help="output file (.onnx)")
    p.add_argument("--which", choices=("latest", "best"), default="latest", help="checkpoint (default latest)")
    p.add_argument(
        "--limit", type=float, default=None, help="RbSL: the limit l (violations per episode) baked in as the default"
    )
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=_cmd_export)
