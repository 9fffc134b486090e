#!/usr/bin/env bash
# Configures and builds the toolkit (Release) into ./build. Used by the two README commands.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)"
