#!/usr/bin/env bash
# Rebuild the shipped tiny datasets in datasets/ (about 3 minutes on 2 cores).
#   bash scripts/make_datasets.sh [EPISODES] [--force]
# Expert data use seed 0, random data seed 1, so the two never share a scene.
set -euo pipefail
cd "$(dirname "$0")/.."
episodes="${1:-500}"
force="${2:-}"
for task in reach push pickandplace slide; do
  .venv/bin/rbsl-lab datasets make --task "$task" --policy expert --episodes "$episodes" --seed 0 \
    --workers 2 --out "datasets/${task}_expert.npz" $force
  .venv/bin/rbsl-lab datasets make --task "$task" --policy random --episodes "$episodes" --seed 1 \
    --workers 2 --out "datasets/${task}_random.npz" $force
done
( cd datasets && sha256sum -- *.npz > SHA256SUMS )
.venv/bin/rbsl-lab datasets list datasets
