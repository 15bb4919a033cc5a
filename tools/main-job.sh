#!/usr/bin/env bash
# The main job (README command 1) on a fresh Debian 12 machine: set-up, release build, train the
# paper's formation with the tuned defaults, evaluate it on 100 held-out episodes against the
# analytic controller, and draw the paper's figures for the run.
#   tools/main-job.sh              everything into runs/default (replaced if it exists)
#   FORMATION_RUN=runs/x tools/main-job.sh
set -euo pipefail
cd "$(dirname "$0")/.."
run=${FORMATION_RUN:-runs/default}

tools/setup.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)" --target formation
bin=build/release/trainer/formation

start=$(date +%s)
"$bin" train --out "$run" --force
end=$(date +%s)
echo "main-job: training wall time $((end - start)) s"

"$bin" eval --checkpoint "$run/actor.bin" --episodes 100 --trajectories "$run/trajectories.csv"
"$bin" eval --checkpoint "$run/actor.bin" --episodes 100 --json > "$run/eval.json"

if /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  /usr/bin/python3 tools/plot_run.py --metrics "$run/metrics.jsonl" --out "$run/learning_curve.png"
  /usr/bin/python3 tools/plot_run.py --trajectories "$run/trajectories.csv" --controller learned \
    --out-dir "$run/plots"
  echo "main-job: plots in $run/learning_curve.png and $run/plots/"
else
  echo "main-job: warning: /usr/bin/python3 with matplotlib not found; no plots" >&2
fi
