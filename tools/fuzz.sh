#!/usr/bin/env bash
# A time-boxed fuzzing run (docs/fuzzing.md): builds the fuzz preset (clang++, libFuzzer, ASan +
# UBSan), writes this build's seeds, then runs every fuzz target (or the ones named) for SECONDS
# each, one after another, at the lowest priority. Prints per target the executions and
# executions per second (libFuzzer's -print_final_stats); fails on any crash, leak, sanitizer
# report, timeout or out-of-memory, naming the reproducer it saved.
#   tools/fuzz.sh [SECONDS] [TARGET...]        SECONDS default 60; targets: tests/fuzz/CMakeLists.txt
#   FORMATION_FUZZ_WORK=DIR tools/fuzz.sh ...  the growing corpus and findings (default build/fuzz/work)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=60
if [ $# -gt 0 ]; then
  seconds=$1
  shift
fi
if ! [[ $seconds =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "fuzz.sh: SECONDS = '$seconds' is invalid; valid: a whole number >= 1" >&2
  exit 2
fi
all=(full_checkpoint maddpg_checkpoint actor_export deploy_actor config_toml cli metrics
     deploy_messages)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then targets=("${all[@]}"); fi
for t in "${targets[@]}"; do
  if [[ " ${all[*]} " != *" $t "* ]]; then
    echo "fuzz.sh: no fuzz target '$t' (valid: ${all[*]})" >&2
    exit 2
  fi
done
if ! command -v clang++ >/dev/null; then
  echo "fuzz.sh: clang++ not found (tools/setup.sh installs clang and libclang-rt-14-dev)" >&2
  exit 2
fi
work=$(realpath -m "${FORMATION_FUZZ_WORK:-$root/build/fuzz/work}")

cd "$root"
cmake --preset fuzz >/dev/null
nice -n 10 cmake --build --preset fuzz -j "$(nproc)" >/dev/null
bin=$root/build/fuzz/tests/fuzz
rm -rf "$root/build/fuzz/seeds"
"$bin/fuzz_make_seeds" "$root/build/fuzz/seeds"

failed=()
for t in "${targets[@]}"; do
  corpus=$work/corpus/$t
  out=$work/runs/$t
  mkdir -p "$corpus" "$out/earlier"
  rm -f "$out"/fuzz-*.log
  # Reproducers of an earlier run are kept, out of the way of this run's.
  find "$out" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' \
    -o -name 'oom-*' \) -exec mv -t "$out/earlier" {} +
  # -jobs=1: libFuzzer runs the target in a child and logs to fuzz-0.log in the working
  # directory. The limits: bad input must never make a parser allocate hugely.
  status=0
  (cd "$out" && nice -n 19 "$bin/fuzz_$t" -jobs=1 -max_total_time="$seconds" \
     -print_final_stats=1 -rss_limit_mb=2048 -malloc_limit_mb=1024 -timeout=10 \
     -close_fd_mask=1 -artifact_prefix="$out/" \
     "$corpus" "$root/tests/fuzz/corpus/$t" "$root/build/fuzz/seeds/$t" >/dev/null 2>&1) ||
    status=$?
  log=$out/fuzz-0.log
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -1)
  findings=$(find "$out" -maxdepth 1 -type f \( -name 'crash-*' -o -name 'leak-*' \
               -o -name 'timeout-*' -o -name 'oom-*' \) | sort)
  printf 'fuzz %-18s %12s executions %8s exec/s  peak RSS %s MB\n' "$t" "${execs:-?}" \
    "${rate:-?}" "${rss:-?}"
  if [ "$status" != 0 ] || [ -n "$findings" ] || [ -z "$execs" ]; then
    failed+=("$t")
    echo "fuzz.sh: $t failed (exit $status); log $log" >&2
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$log" | head -5 >&2 || true
    for f in $findings; do echo "fuzz.sh: reproducer $f" >&2; done
  fi
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: findings in ${failed[*]} (reproduce: build/fuzz/tests/fuzz/fuzz_<target> FILE)" >&2
  exit 1
fi
