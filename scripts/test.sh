#!/usr/bin/env bash
# README test command: install what is missing, build, run the everyday test suite.
# Slow end-to-end tests: ctest --test-dir build -L slow
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
ctest --test-dir build -L unit --output-on-failure -j"$(nproc)"
