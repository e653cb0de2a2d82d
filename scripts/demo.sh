#!/usr/bin/env bash
# Installs dependencies, builds the examples and runs the main demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake --preset default -DCOTRACK_BUILD_TESTS=OFF -DCOTRACK_BUILD_BENCHMARKS=OFF
cmake --build --preset default --target demo
./build/default/examples/demo "$@"
