#!/usr/bin/env bash
# Rebuild notebooks/results: the finished runs notebook 08 tabulates beside the paper's Table I
# (the RbSL run is the shipped agent, scripts/make_notebook_agent.sh). A tiny-preset WGCSL run on
# the shipped ReachObstacle data, mixture 0.1-0.9, seed 0 (~1 min on 2 cores); only its config,
# data record, metrics and summary are kept (no checkpoints, no episodes: a few kB).
set -euo pipefail
cd "$(dirname "$0")/.."
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
.venv/bin/rbsl-lab train --algo wgcsl --task reach --mix 0.1-0.9 --seed 0 --preset tiny --out "$tmp/run"
out=notebooks/results/wgcsl_reach_0.1-0.9_0
rm -rf "$out.new" && mkdir -p "$out.new"
cp "$tmp/run/config.json" "$tmp/run/data.json" "$tmp/run/summary.json" "$tmp/run/metrics.jsonl" "$out.new/"
rm -rf "$out" && mv "$out.new" "$out"
du -sh notebooks/results
