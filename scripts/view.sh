#!/usr/bin/env bash
# Opens an example's CSV in the 3D replay page (viewer/, docs/viewer.md).
#   scripts/view.sh FILE.csv [--port P] [--fov DEG]  serve on 127.0.0.1 and print the URL (Ctrl-C stops)
#   scripts/view.sh FILE.csv --png OUT.png [--at T] [--size WxH] [--fov DEG]
#                                                    render one frame with headless Chromium instead
# --fov: camera half angle for a CSV without a<k>_fov_deg columns (default 60).
# Installs what is missing first (scripts/install-viewer-deps.sh).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
usage() { sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
[ $# -ge 1 ] || usage
csv="$1"; shift
[ -f "$csv" ] || { echo "view: no such file: $csv" >&2; exit 2; }
png="" at="" size="" fov="" port=8765
while [ $# -gt 0 ]; do
  case "$1" in
    --png) png="${2:?}"; shift 2 ;;
    --at) at="${2:?}"; shift 2 ;;
    --size) size="${2:?}"; shift 2 ;;
    --port) port="${2:?}"; shift 2 ;;
    --fov) fov="${2:?}"; shift 2 ;;
    *) usage ;;
  esac
done
if [ -n "$png" ]; then
  bash "$root/scripts/install-viewer-deps.sh" > /dev/null
  args=("$csv" "$png")
  [ -n "$at" ] && args+=(--at "$at")
  [ -n "$size" ] && args+=(--size "$size")
  [ -n "$fov" ] && args+=(--fov "$fov")
  exec node "$root/viewer/render.mjs" "${args[@]}"
fi
bash "$root/scripts/install-viewer-deps.sh" --no-chromium > /dev/null
args=("$csv" --port "$port")
[ -n "$fov" ] && args+=(--fov "$fov")
exec node "$root/viewer/serve.mjs" "${args[@]}"
