#!/usr/bin/env bash
# Create .venv with rbsl_lab and its pinned dependencies (about a minute on a fresh machine).
#   bash scripts/setup.sh         runtime only
#   bash scripts/setup.sh --dev   plus tests and linters, and the extras the tests exercise
#                                 (ray, minari, tensorboard: pyproject's [scale]; onnx,
#                                 onnxruntime, onnxscript: [deploy])
# torch goes first and alone: torch==2.13.0 is a CPU wheel on this machine's disk, while any
# looser spec (asked for by another package) would pull a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
extra=""
if [ "${1:-}" = "--dev" ]; then extra="[dev,scale,deploy]"; fi
python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q -c constraints.txt -e ".${extra}"
echo "rbsl_lab installed in .venv ($(.venv/bin/python -c 'import rbsl_lab; print(rbsl_lab.__version__)'))"
