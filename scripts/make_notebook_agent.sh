#!/usr/bin/env bash
# Rebuild the small RbSL agent the notebooks load (notebooks/agents/rbsl_reach_0.1-0.9):
# a tiny-preset run on the shipped ReachObstacle data (mixture 0.1-0.9, seed 0; ~2 min on 2 cores),
# keeping only what rbsl_lab.train.load_agent and rbsl_lab.viz.episodes.run_episodes read:
# config.json, data.json, summary.json, metrics.jsonl, evals/final.npz and the latest checkpoint
# stripped to the agent's weights (no optimiser state), ~1.5 MB.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
.venv/bin/rbsl-lab train --algo rbsl --task reach --mix 0.1-0.9 --seed 0 --preset tiny --out "$tmp/run"
out=notebooks/agents/rbsl_reach_0.1-0.9
rm -rf "$out.new" && mkdir -p "$out.new/checkpoints" "$out.new/evals"
cp "$tmp/run/config.json" "$tmp/run/data.json" "$tmp/run/summary.json" "$tmp/run/metrics.jsonl" "$out.new/"
cp "$tmp/run/evals/final.npz" "$out.new/evals/"
.venv/bin/python - "$tmp/run/checkpoints/latest.pt" "$out.new/checkpoints/latest.pt" <<'PY'
import sys

import torch

state = torch.load(sys.argv[1], weights_only=True)
torch.save({"agent": state["agent"], "cycle": state["cycle"]}, sys.argv[2])
PY
rm -rf "$out" && mv "$out.new" "$out"
du -sh "$out"
