#!/usr/bin/env bash
# Installs dependencies, builds the main example and runs it: two quadrotors
# tracking a moving target (thesis section 6.4.2), then turns its CSV into PNG
# figures. Everything lands in out/. Extra arguments go to track_moving
# (e.g. --agents 1, --seed 3, --plant rk4).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# The same configuration as scripts/test.sh (no cache overrides, which would
# stick and leave test.sh with no tests); only track_moving is built.
cmake --preset default
cmake --build --preset default --target track_moving
./build/default/examples/track_moving --agents 2 --out out "$@"
/usr/bin/python3 examples/plot.py out
echo "demo: CSV and PNG files are in $(pwd)/out/:"
ls out/track_moving_*
