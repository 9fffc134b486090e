#!/usr/bin/env bash
# README main command: install what is missing, build (Release), run the main job:
# the paper's pipeline at the quick budget (<= 15 min on 2 cores) into out/quick/REPORT.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/apps/fizzy reproduce --budget quick --seed 0 --out out/quick "$@"
echo "Report: out/quick/REPORT.md (figures in out/quick/figures/)"
