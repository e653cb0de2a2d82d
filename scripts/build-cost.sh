#!/usr/bin/env bash
# Build-cost benchmark: compiles a fixed set of representative translation
# units one at a time with the default preset's flags and prints, per unit, the
# compiler's CPU seconds (user + system) and peak resident memory
# (/usr/bin/time -v). Each unit is what a user's controller file looks like: a
# team's TrackingNmpc<Team, Target, 20> with a call of step(), header-only. The
# last unit uses the one-quadrotor NMPC through `extern template` (the instance
# compiled elsewhere, as cotrack's own tests and examples do).
#
#   bash scripts/build-cost.sh            the units (about 10 CPU-minutes with g++ 12)
#   bash scripts/build-cost.sh --full     also time scripts/demo.sh and .ci/run on
#                                         fresh clones of HEAD (wall clock; about an hour)
#   CXX=clang++ bash scripts/build-cost.sh   another compiler
#   UNITS="1q-cp 2q-cv" bash scripts/build-cost.sh   a subset (names as printed)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
full=0
[ "${1:-}" = "--full" ] && full=1
bash scripts/install-deps.sh >/dev/null
cxx=${CXX:-g++}
# The default preset's flags (CMakePresets.json): RelWithDebInfo as -O2 -g1.
flags=(-std=c++20 -O2 -g1 -DNDEBUG -I"$root/include" -isystem /usr/include/eigen3)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# name | team type | target model | agent constructors
units=(
  "1q-cp|Team<Multirotor<4>>|ConstantPosition|q"
  "2q-cp|HomogeneousTeam<Multirotor<4>, 2>|ConstantPosition|q, q"
  "4q-cp|HomogeneousTeam<Multirotor<4>, 4>|ConstantPosition|q, q, q, q"
  "2q-cv|HomogeneousTeam<Multirotor<4>, 2>|ConstantVelocity|q, q"
  "quad-hex-cp|Team<Multirotor<4>, Multirotor<6>>|ConstantPosition|q, presets::tilted_hexarotor()"
  "1q-cp-extern|Team<Multirotor<4>>|ConstantPosition|q"
)

write_unit() {  # name team target agents
  local file=$work/$1.cpp
  {
    echo "#include <cotrack/model/multirotor.hpp>"
    echo "#include <cotrack/model/presets.hpp>"
    echo "#include <cotrack/model/target.hpp>"
    echo "#include <cotrack/ocp/team.hpp>"
    echo "#include <cotrack/nmpc/tracking_nmpc.hpp>"
    echo "using namespace cotrack;"
    echo "using TeamT = $2;"
    echo "using Nmpc = TrackingNmpc<TeamT, $3, 20>;"
    if [[ $1 == *-extern ]]; then echo "extern template class cotrack::TrackingNmpc<TeamT, $3, 20>;"; fi
    echo "int main() {"
    echo "  const auto q = presets::thesis_quadrotor();"
    echo "  Nmpc nmpc(TeamT($4), $3{}, NmpcSettings{});"
    echo "  const Nmpc::State x = Nmpc::State::Zero();"
    echo "  const NmpcResult r = nmpc.step(x, Nmpc::CovarianceMatrix::Identity());"
    echo "  return static_cast<int>(r.status);"
    echo "}"
  } > "$file"
  echo "$file"
}

isa=$(grep -o -w -m1 'avx512f' /proc/cpuinfo || grep -o -w -m1 'avx2' /proc/cpuinfo || echo "no AVX2")
echo "build-cost: $($cxx --version | head -1); $(nproc) cores; $(lscpu | sed -n 's/^Model name: *//p' | head -1) ($isa)"
echo "build-cost: flags ${flags[*]}"
printf '%-14s %10s %12s\n' unit cpu_s peak_MB
for entry in "${units[@]}"; do
  IFS='|' read -r name team target agents <<< "$entry"
  if [ -n "${UNITS:-}" ] && [[ " $UNITS " != *" $name "* ]]; then continue; fi
  file=$(write_unit "$name" "$team" "$target" "$agents")
  log=$work/$name.time
  /usr/bin/time -v "$cxx" "${flags[@]}" -c "$file" -o "$work/$name.o" 2> "$log" || { cat "$log"; exit 1; }
  user=$(sed -n 's/^\s*User time (seconds): //p' "$log")
  sys=$(sed -n 's/^\s*System time (seconds): //p' "$log")
  rss=$(sed -n 's/^\s*Maximum resident set size (kbytes): //p' "$log")
  awk -v n="$name" -v u="$user" -v s="$sys" -v m="$rss" 'BEGIN { printf "%-14s %10.1f %12.0f\n", n, u + s, m / 1024 }'
done

if [ "$full" = 1 ]; then
  for what in demo ci; do
    clone=$work/clone-$what
    git clone -q "$root" "$clone"
    start=$(date +%s)
    if [ "$what" = demo ]; then
      (cd "$clone" && bash scripts/demo.sh > "$work/$what.log" 2>&1)
    else
      (cd "$clone" && CI=true bash .ci/run > "$work/$what.log" 2>&1)
    fi
    echo "build-cost: fresh clone, $what: $(( $(date +%s) - start )) s wall"
  done
fi
