#!/usr/bin/env python3
"""Formation-steps/s of formation.FormationEnv.step from Python (B = 16384, 2 threads, random
actions) against the C++ BM_EnvStep of the same run (same B, threads, OpenMP, the automatic
kernel path), so the ratio is measured under one machine state.

    PYTHONPATH=build/release/python /usr/bin/python3 bench/python/env_step.py \
        --bench build/release/bench/envs/bench_envs [--out bench/results/python-env-step.json]
"""
import argparse
import json
import subprocess
import sys
import time

import numpy as np

import formation


def cpp_steps_per_second(bench, formations, threads):
    # The automatic path is the widest one the CPU has: the fastest BM_EnvStep that ran.
    flt = f"BM_EnvStep/B:{formations}/threads:{threads}/tbb:0/"
    out = subprocess.run([bench, f"--benchmark_filter={flt}", "--benchmark_format=json",
                          "--benchmark_min_time=0.5"], check=True, capture_output=True, text=True)
    runs = [b for b in json.loads(out.stdout)["benchmarks"] if "error_occurred" not in b]
    best = max(runs, key=lambda b: b["items_per_second"])
    return best["name"], best["items_per_second"]


def python_steps_per_second(formations, threads, seconds):
    env = formation.FormationEnv(num_formations=formations, seed=1, threads=threads)
    env.reset()
    rng = np.random.default_rng(1)
    robots = env.observations().shape[1]
    actions = [rng.uniform(-1, 1, size=(formations, robots, 2)).astype(np.float32)
               for _ in range(8)]
    for a in actions:  # warm-up
        env.step(a)
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions:
            env.step(a)
        steps += len(actions)
    elapsed = time.perf_counter() - start
    return steps * formations / elapsed


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bench", required=True, help="the bench_envs binary")
    p.add_argument("--formations", type=int, default=16384)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--out", help="write the figures as JSON here")
    args = p.parse_args()
    py = python_steps_per_second(args.formations, args.threads, args.seconds)
    name, cpp = cpp_steps_per_second(args.bench, args.formations, args.threads)
    result = {"formations": args.formations, "threads": args.threads,
              "python_formation_steps_per_second": py, "cpp_benchmark": name,
              "cpp_formation_steps_per_second": cpp, "python_over_cpp": py / cpp}
    print(f"python {py / 1e6:.1f} M formation-steps/s, C++ {name} {cpp / 1e6:.1f} M/s: "
          f"{100 * py / cpp:.0f}%")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
