#!/usr/bin/env bash
# Regenerates the shipped gait files with the project's own command (run from the repo root).
# Each file's provenance repeats its command. Chains: minimum COT (any basin), and robust
# (a gait that the shipped DLQR spec brings back from x* (1 +- 5 %) within 50 steps).
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-all}" in
  mincot|all)
    hybridkit gait solve gaits/running.yaml --starts 6 --seed 5 -o gaits/running_level_mincot.json
    hybridkit gait solve gaits/running.yaml --slope 5 --warm-start gaits/running_level_mincot.json \
      -o gaits/running_slope5_mincot.json ;;&
  robust|all)
    hybridkit gait solve gaits/running.yaml --robust 0.05 --robust-controller controllers/dlqr.yaml \
      --starts 8 --seed 2 -o gaits/running_level.json
    hybridkit gait solve gaits/running.yaml --slope 5 --warm-start gaits/running_level.json \
      --robust 0.05 --robust-controller controllers/dlqr.yaml -o gaits/running_slope5.json ;;
esac
