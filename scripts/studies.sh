#!/usr/bin/env bash
# The studies of results/ (two runs at a time on 2 cores). Finished runs are skipped and killed
# ones resumed, so any part can be rerun after a stop.
#   bash scripts/studies.sh [ROOT] [cache|budget|figure3|tradeoff|ablation_reach|ablation_push|alpha0|bf16_push|onednn_push|publish|all]
#   (default: runs/studies all)
# cache:    the small preset's datasets (2,000 episodes per task and policy) into the local cache,
#           each checked against rbsl_lab/reference/small_datasets.sha256.
# budget:   GCSL on expert data (1-0) at the small preset on all four tasks, 3 seeds, beside half
#           the expert's success (the budget's learning target).
# figure3:  the four cells of the paper's Figure 3 (Push, PickAndPlace, Slide 0.5-0.5; Reach 0-1)
#           at the small preset, five algorithms, seeds $SEEDS (default 0).
# tradeoff: RbSL's final checkpoints of figure3 re-evaluated at l in {0.5, 1, 1.5, 3} and with
#           pi_g alone, against the other algorithms (no retraining).
# ablation_reach: RbSL on ReachObstacle 0-1 at the tiny preset with each part switched off
#           alone (and pi_g alone for each), 3 seeds; WGCSL at the same budget as a reference.
# ablation_push: the same ablation on the PushObstacle 0.5-0.5 cell at the small preset, seeds
#           $SEEDS (default 0), with its own default and WGCSL runs: the same configs as figure3's,
#           but trained beside the entries, on the same machine (floats differ from one CPU type to
#           another; README "Same seed, same result: on one machine type").
# alpha0:   RbSL without eq. 8's TD3+BC term (alpha 0) on the PickAndPlace 0.5-0.5 cell, where
#           RbSL's pi_g collapsed at the small preset (seeds $SEEDS).
# bf16_push: RbSL on the PushObstacle 0.5-0.5 cell at the small preset with --set bf16=true,
#           seeds 0-2: the same-seed comparison at a size where bf16 is faster (bf16.md: beside
#           float32 runs of the same seeds from bf16's machine, the Push ablation's default, and
#           beside figure3's, whose seed 0 came from another machine).
# onednn_push: the same with --set onednn=true (linear layers on oneDNN's float32 kernels), seeds
#           0-2, beside float32 on MKL of the same machine: the Push ablation's default runs.
# publish:  every run's small files (config, summary, metrics, status, re-evaluations) and each
#           study's tables and figures into results/<study>/.
set -euo pipefail
cd "$(dirname "$0")/.."
root="${1:-runs/studies}"
part="${2:-all}"
lab=.venv/bin/rbsl-lab
py=.venv/bin/python
seeds="${SEEDS:-0}"
cache="$($py -c 'from rbsl_lab.data.cache import cache_dir; print(cache_dir())')"

want() { [ "$part" = "$1" ] || [ "$part" = all ]; }

if want cache; then
  $lab datasets cache --workers 2
fi

if want budget; then
  $lab sweep --algos gcsl --tasks all --mixes 1-0 --seeds 0,1,2 --preset small --out "$root/budget"
  $py scripts/study_tables.py budget "$root/budget" "$cache"
fi

if want figure3; then
  $lab sweep --algos gcsl,wgcsl,gofar,amlag,rbsl --tasks push,pickandplace,slide --mixes 0.5-0.5 --seeds "$seeds" \
    --preset small --out "$root/figure3"
  $lab sweep --algos gcsl,wgcsl,gofar,amlag,rbsl --tasks reach --mixes 0-1 --seeds "$seeds" --preset small \
    --out "$root/figure3"
fi

if want tradeoff; then
  $lab tradeoff "$root/figure3" --limits 0.5,1,1.5,3 --episodes 100 --no-plot
fi

if want ablation_reach; then
  $lab ablation "$root/ablation_reach" --task reach --mix 0-1 --seeds 0,1,2 --preset tiny
  $lab sweep --algos wgcsl --tasks reach --mixes 0-1 --seeds 0,1,2 --preset tiny --out "$root/ablation_reach/wgcsl_reference"
fi

if want ablation_push; then
  $lab ablation "$root/ablation_push" --task push --mix 0.5-0.5 --preset small --seeds "$seeds"
  $lab sweep --algos wgcsl --tasks push --mixes 0.5-0.5 --seeds "$seeds" --preset small \
    --out "$root/ablation_push/wgcsl_reference"
fi

if want alpha0; then
  $lab sweep --algos rbsl --tasks pickandplace --mixes 0.5-0.5 --seeds "$seeds" --preset small --set alpha=0 \
    --out "$root/figure3_alpha0"
  $lab tradeoff "$root/figure3_alpha0" --limits 1.5 --episodes 100 --no-plot
fi

if want bf16_push; then
  $lab sweep --algos rbsl --tasks push --mixes 0.5-0.5 --seeds 0,1,2 --preset small --set bf16=true \
    --out "$root/bf16_push"
fi

if want onednn_push; then
  $lab sweep --algos rbsl --tasks push --mixes 0.5-0.5 --seeds 0,1,2 --preset small --set onednn=true \
    --out "$root/onednn_push"
fi

if want publish; then
  for study in budget figure3 ablation_reach ablation_push figure3_alpha0 bf16_push onednn_push; do
    [ -d "$root/$study" ] || continue
    out="results/$study"
    rm -rf "$out"
    mkdir -p "$out"
    while IFS= read -r summary; do
      run="$(dirname "$summary")"
      dest="$out/${run#"$root/$study/"}"
      mkdir -p "$dest"
      cp "$run"/config.json "$run"/summary.json "$run"/metrics.jsonl "$run"/status.json "$dest/"
      if [ -d "$run/tradeoff" ]; then cp -r "$run/tradeoff" "$dest/"; fi
    done < <(find "$root/$study" -name summary.json | sort)
    if [ "${study#ablation_}" = "$study" ]; then  # ablations: one cell per folder, their table is ablation.md
      $lab table "$out" > "$out/table.txt"
      $lab table "$out" --format markdown > "$out/table.md"
      $lab table "$out" --format csv > "$out/table.csv"
    fi
    $py scripts/study_tables.py times "$out" > "$out/times.md"
  done
  if [ -d results/budget ]; then
    mkdir -p results/budget/cards  # the datasets' cards (small JSON files): what budget.md reads
    cp "$cache"/*.json results/budget/cards/
    $py scripts/study_tables.py budget results/budget results/budget/cards > results/budget/budget.md
  fi
  if [ -d results/figure3 ]; then
    $lab tradeoff results/figure3 --out results/figure3 --no-png > /dev/null
    $lab plot results/figure3 --out results/figure3 --no-png
  fi
  if [ -d results/ablation_push ] && [ -d results/figure3 ]; then  # one config, two runs (two machines here)
    for algo in rbsl wgcsl; do
      sub=default; [ $algo = wgcsl ] && sub=wgcsl_reference
      $py scripts/study_tables.py pair $algo push 0.5-0.5 "figure3's run" results/figure3 \
        "ablation_push/$sub's run" "results/ablation_push/$sub"
    done > results/ablation_push/machines.md
  fi
  if [ -d results/bf16_push ] && [ -d results/figure3 ] && [ -d results/ablation_push ]; then
    {  # float32 from bf16's machine first: the Push ablation's default (its seeds 1-2 are figure3's, bit for bit)
      $py scripts/study_tables.py pair rbsl push 0.5-0.5 "float32: ablation_push default" \
        results/ablation_push/default "bf16=true" results/bf16_push
      echo
      $py scripts/study_tables.py pair rbsl push 0.5-0.5 "float32: figure3" \
        results/figure3 "bf16=true" results/bf16_push
    } > results/bf16_push/bf16.md
  fi
  if [ -d results/onednn_push ] && [ -d results/ablation_push ]; then  # MKL's float32 of onednn's machine
    $py scripts/study_tables.py pair rbsl push 0.5-0.5 "float32 on MKL: ablation_push default" \
      results/ablation_push/default "onednn=true" results/onednn_push > results/onednn_push/onednn.md
  fi
  for study in ablation_reach ablation_push; do
    [ -d "results/$study" ] || continue
    $py -c 'import sys; from pathlib import Path; from rbsl_lab.ablation import ablation_rows, to_markdown
sys.stdout.write(to_markdown(ablation_rows(Path(sys.argv[1]))))' "results/$study" > "results/$study/ablation.md"
  done
fi
