#!/usr/bin/env bash
# Installs what the 3D replay page (viewer/, docs/viewer.md) needs, skipping
# what is present: Debian's nodejs and npm, Chromium (for --png and the browser
# test; --no-chromium skips it), then the page's pinned npm packages
# (viewer/package-lock.json, `npm ci`). Run as root (or with sudo) on Debian 12.
set -euo pipefail
cd "$(dirname "$0")/.."
want_chromium=1
[ "${1:-}" = "--no-chromium" ] && want_chromium=0

missing=()
command -v node > /dev/null || missing+=(nodejs)
command -v npm > /dev/null || missing+=(npm)
if [ "$want_chromium" = 1 ] && ! command -v chromium > /dev/null && [ -z "${CHROMIUM:-}" ]; then
  missing+=(chromium fonts-dejavu-core)
fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-viewer-deps: installing ${missing[*]}"
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# npm ci when node_modules is missing or older than the lock file.
stamp=viewer/node_modules/.package-lock.json
if [ ! -f "$stamp" ] || [ viewer/package-lock.json -nt "$stamp" ]; then
  echo "install-viewer-deps: npm ci in viewer/"
  (cd viewer && npm ci --no-audit --no-fund --loglevel=error)
fi
echo "install-viewer-deps: node $(node --version), three $(node -p "require('./viewer/node_modules/three/package.json').version")$(
  [ "$want_chromium" = 1 ] && echo ", $(${CHROMIUM:-chromium} --version 2>/dev/null | head -1)")"
