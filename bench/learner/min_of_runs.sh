#!/usr/bin/env bash
# Minimum wall and CPU time per benchmark over N alternating runs of one or more learner_bench
# binaries (for before/after comparisons on a machine shared with other jobs: the minimum is the
# run least disturbed by them). Usage:
#   bench/learner/min_of_runs.sh N 'filter regex' label=path/to/learner_bench [label=path ...]
set -euo pipefail
n=$1
filter=$2
shift 2
for ((r = 0; r < n; r++)); do
  for spec in "$@"; do
    label=${spec%%=*}
    bin=${spec#*=}
    "$bin" --benchmark_filter="$filter" --benchmark_min_time=0.3 --benchmark_format=json 2>/dev/null |
      python3 -c '
import json, sys
for b in json.load(sys.stdin)["benchmarks"]:
    s = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
    print(sys.argv[1], b["name"].replace("/real_time", ""), b["real_time"] * s, b["cpu_time"] * s,
          b.get("flops", 0.0) * b["real_time"] * s)' "$label"
  done
done | python3 -c '
import sys
best = {}
for line in sys.stdin:
    label, name, wall, cpu, flop = line.split()
    k = (name, label)
    wall, cpu, flop = float(wall), float(cpu), float(flop)
    w, c, _ = best.get(k, (wall, cpu, flop))
    best[k] = (min(w, wall), min(c, cpu), flop)
print("%-62s %-8s %11s %11s %10s %9s" % ("benchmark", "label", "min wall", "min cpu", "GF/s wall", "GF/s cpu"))
for (name, label), (w, c, f) in sorted(best.items()):
    print(f"{name:62s} {label:8s} {w*1e3:9.3f}ms {c*1e3:9.3f}ms {f/w/1e9:10.2f} {f/c/1e9:9.2f}")'
