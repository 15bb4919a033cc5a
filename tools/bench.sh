#!/usr/bin/env bash
# Every Google Benchmark binary of the release build, one after another, each writing its JSON to
# OUT/<binary>.json (default bench/results/run-<UTC date-time>). Builds first. Extra arguments go
# to every binary (e.g. --benchmark_repetitions=3). Run it on an idle machine: the binaries use
# both cores, and anything else running moves their figures (docs/benchmarks.md).
#   tools/bench.sh [OUT] [google-benchmark flags...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=$root/bench/results/run-$(date -u +%Y-%m-%dT%H%M)
if [ $# -gt 0 ] && [ "${1#-}" = "$1" ]; then  # a first argument that is not a flag is OUT
  out=$(realpath -m "$1")                      # relative to the caller's directory
  shift
fi
cd "$root"
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" >/dev/null
mkdir -p "$out"
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
for bin in machine/bench_machine envs/bench_envs learner/learner_bench trainer/bench_trainer \
  deploy/bench_deploy io/bench_io; do
  name=$(basename "$bin")
  echo "bench: $name -> $out/$name.json" >&2
  "build/release/bench/$bin" --benchmark_out="$out/$name.json" --benchmark_out_format=json "$@" \
    >/dev/null
  [ -s "$out/$name.json" ] || rm -f "$out/$name.json"  # a --benchmark_filter that matched nothing
done
