#!/usr/bin/env bash
# Installs dependencies, builds and runs every test. Optional argument: the CMake
# preset (default, debug, asan, fuzz). Exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-default}
bash scripts/install-deps.sh
cmake --preset "$preset"
cmake --build --preset "$preset"
ctest --preset "$preset"
