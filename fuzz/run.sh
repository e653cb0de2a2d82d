#!/usr/bin/env bash
# One fuzzing run on one core: run.sh FUZZER SECONDS WORK_DIR SEED_DIR...
# New inputs go to WORK_DIR/corpus, a finding to WORK_DIR/ (crash-*, leak-*,
# timeout-*, oom-*); the seed directories are only read. Exits non-zero on a
# finding. libFuzzer's final statistics (exec/s, coverage) end the output.
# With FUZZ_RUNS=N in the environment the run is reproducible: seed 1, at most
# N inputs (and still at most SECONDS), so a slower machine runs a prefix of
# the same inputs and CI cannot fail by chance.
set -euo pipefail
fuzzer=$1 seconds=$2 work=$3
shift 3
mkdir -p "$work/corpus"
reproducible=()
if [ -n "${FUZZ_RUNS:-}" ]; then
  rm -rf "$work/corpus" && mkdir -p "$work/corpus"  # a previous run's inputs would change the sequence
  reproducible=(-runs="$FUZZ_RUNS" -seed=1)
fi
exec "$fuzzer" "${reproducible[@]}" -max_total_time="$seconds" -print_final_stats=1 -rss_limit_mb=4096 -timeout=60 \
  -artifact_prefix="$work/" "$work/corpus" "$@"
