#!/usr/bin/env bash
# Installs the Debian packages that the build, tests, benchmarks, plots,
# scripts/build-cost.sh (time) and the fuzz preset (clang 14 with libFuzzer) need, skipping those already present. Run as
# root (or with sudo) on Debian 12.
set -euo pipefail

packages=(cmake g++ make libeigen3-dev libsundials-dev libbenchmark-dev python3-matplotlib time
          cyclonedds-dev cyclonedds-tools clang-14 libclang-rt-14-dev)
missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all dependencies present (${packages[*]})"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
