#!/usr/bin/env bash
# Regenerate every number of the README's "Results" section (two runs at a time on 2 cores).
#   bash scripts/readme_results.sh [ROOT] [reach|push_tiny|push|publish|all]     (default: runs/readme all)
# reach: ReachObstacle 0.1-0.9 at the tiny preset, the five algorithms and two RbSL variants,
#        3 seeds (~25 min here, on a shared machine).
# push_tiny: PushObstacle 0.5-0.5 (five algorithms) and 1-0 (GCSL, WGCSL, RbSL) at the tiny
#        preset, 3 seeds (~15 min).
# push:  PushObstacle 1-0 at a larger budget (3 x 256, 10,000 goal-side updates, lr 1e-3) on
#        2,000 expert episodes, RbSL and WGCSL, 3 seeds, then RbSL's final checkpoints
#        re-evaluated with pi_g alone and at several limits (~90 min here, on a shared machine).
# publish: copy every run's small files (config, summary, metrics, re-evaluations) and each
#        study's tables to results/readme/, where the README's numbers and notebook 09 read them.
# Finished runs are skipped and killed ones resumed, so the script can be rerun after a stop.
set -euo pipefail
cd "$(dirname "$0")/.."
root="${1:-runs/readme}"
part="${2:-all}"
lab=.venv/bin/rbsl-lab
seeds=0,1,2

# evaluate OUT.json RUN_DIR [eval flags]: rbsl-lab eval --json into OUT.json, once (written whole or not at all)
evaluate() {
  local out="$1"
  shift
  [ -f "$out" ] && return 0
  $lab eval "$@" --json > "$out.tmp" && mv "$out.tmp" "$out"
}

if [ "$part" = reach ] || [ "$part" = all ]; then
  $lab sweep --algos gcsl,wgcsl,gofar,amlag,rbsl --tasks reach --mixes 0.1-0.9 --seeds $seeds --out "$root/reach"
  $lab sweep --algos rbsl --tasks reach --mixes 0.1-0.9 --seeds $seeds --set filtering=release --out "$root/reach_filtering"
  $lab sweep --algos rbsl --tasks reach --mixes 0.1-0.9 --seeds $seeds --variant release --out "$root/reach_release"
  for d in reach reach_filtering reach_release; do
    $lab table "$root/$d"
    for run in "$root/$d"/rbsl_*; do
      evaluate "$run/evals_readme_pi_g.json" "$run" --no-recovery
    done
    .venv/bin/python scripts/limit_table.py "$root/$d"/rbsl_*
  done
fi

if [ "$part" = push_tiny ] || [ "$part" = all ]; then
  $lab sweep --algos gcsl,wgcsl,gofar,amlag,rbsl --tasks push --mixes 0.5-0.5 --seeds $seeds --out "$root/push_tiny"
  $lab sweep --algos gcsl,wgcsl,rbsl --tasks push --mixes 1-0 --seeds $seeds --out "$root/push_tiny"
  $lab table "$root/push_tiny"
fi

if [ "$part" = push ] || [ "$part" = all ]; then
  data="$root/push_data"
  mkdir -p "$data"
  if [ ! -f "$data/push_expert.npz" ]; then
    $lab datasets make --task push --policy expert --episodes 2000 --seed 10 --noise 0.1 --clearance 0.01,0.06 \
      --workers 2 --out "$data/push_expert.npz"
  fi
  cp -n datasets/push_random.npz datasets/push_random.json "$data/"
  big=(--set hidden=256 --set cycles=500 --set lr_goal=1e-3 --set eval_every=100 --set eval_episodes=50)
  $lab sweep --algos rbsl,wgcsl --tasks push --mixes 1-0 --seeds $seeds "${big[@]}" --data-dir "$data" --out "$root/push"
  $lab table "$root/push"
  for run in "$root"/push/rbsl_*; do
    evaluate "$run/evals_readme_pi_g.json" "$run" --no-recovery
    for l in 0.5 1 3; do evaluate "$run/evals_readme_l$l.json" "$run" --limit "$l"; done
  done
  .venv/bin/python scripts/limit_table.py "$root"/push/rbsl_*
fi

if [ "$part" = publish ] || [ "$part" = all ]; then
  for study in reach reach_filtering reach_release push_tiny push; do
    [ -d "$root/$study" ] || continue
    out="results/readme/$study"
    rm -rf "$out"
    for run in "$root/$study"/*/; do
      [ -f "$run/summary.json" ] || continue
      dest="$out/$(basename "$run")"
      mkdir -p "$dest"
      cp "$run"/config.json "$run"/summary.json "$run"/metrics.jsonl "$dest/"
      for f in "$run"/evals_readme_*.json; do [ -f "$f" ] && cp "$f" "$dest/"; done
    done
    $lab table "$root/$study" > "$out/table.txt"
    if ls "$root/$study"/rbsl_*/evals_readme_*.json > /dev/null 2>&1; then
      .venv/bin/python scripts/limit_table.py "$root/$study"/rbsl_* > "$out/rbsl_evaluations.md"
    fi
  done
fi
