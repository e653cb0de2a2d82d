#!/usr/bin/env bash
# CTest entry of the viewer's tests (label viewer): runs the node script given
# first (viewer_test.mjs, page_logic_test.mjs) with the other arguments, or
# prints SKIP and exits 77 (SKIP_RETURN_CODE) when node is missing.
set -euo pipefail
if ! command -v node > /dev/null; then
  echo "SKIP: node not installed (scripts/install-viewer-deps.sh installs it)"
  exit 77
fi
script="$1"
shift
exec node "$(dirname "$0")/$script" "$@"
