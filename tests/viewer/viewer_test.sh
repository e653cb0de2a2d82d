#!/usr/bin/env bash
# CTest entry of the browser test (label viewer): runs viewer_test.mjs with
# node, or prints SKIP and exits 77 (SKIP_RETURN_CODE) when node is missing.
set -euo pipefail
if ! command -v node > /dev/null; then
  echo "SKIP: node not installed (scripts/install-viewer-deps.sh installs it)"
  exit 77
fi
exec node "$(dirname "$0")/viewer_test.mjs" "$@"
