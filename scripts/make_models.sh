#!/usr/bin/env bash
# Make the shipped models in models/ from scratch with the project's own commands.
#
#   scripts/make_models.sh            # all of them (about 25 min on 2 cores)
#   scripts/make_models.sh 2d         # only the unit-square wall-world models (lego, sp, bottleneck, diverse)
#   scripts/make_models.sh depot      # only the depot map model used by the demo and the node
#
# Datasets go to data/ (not tracked); each checkpoint records the dataset's path, sha256 and config.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh >/dev/null
BIN=.venv/bin
WORKERS="${WORKERS:-2}"
what="${1:-all}"
mkdir -p data models

if [ "$what" = all ] || [ "$what" = 2d ]; then
  for scheme in lego sp bottleneck diverse; do
    # 1000 training worlds (walls, all gap classes) x 2 problems: world diversity matters more than
    # problems per world (100 worlds x 20 problems left the CVAE unable to locate gaps); test worlds
    # of lego-bench are disjoint. Training sees each row under the square's 8 symmetries (--augment
    # auto -> d4), so one epoch is 8 passes over the extracted rows: hence the short patience.
    $BIN/lego-dataset --domain 2d --family walls --gap mixed --worlds 1000 --problems 2 --scheme "$scheme" \
      --workers "$WORKERS" --seed 0 --out "data/${scheme}_2d.npz"
    $BIN/lego-train --dataset "data/${scheme}_2d.npz" --out "models/${scheme}_2d.pt" --seed 0 --threads 2 \
      --epochs 40 --patience 5
  done
fi

if [ "$what" = all ] || [ "$what" = depot ]; then
  # The demo map with the node's robot radius (config/planner.yaml: robot_radius 0.2).
  $BIN/lego-dataset --domain map --maps maps/depot.yaml --robot-radius 0.2 --problems 1500 --scheme lego \
    --workers "$WORKERS" --seed 0 --out data/lego_depot.npz
  $BIN/lego-train --dataset data/lego_depot.npz --out models/lego_depot.pt --seed 0 --threads 1
fi
