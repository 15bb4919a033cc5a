#!/usr/bin/env python3
"""Cycles per formation-step of the env step kernel as llvm-mca models them, loop by loop.

For every hot innermost loop of the step (found with perf samples, as op_mix.py does) the loop
body is handed to llvm-mca for the given CPU model, which reports two figures per iteration:
  bound      the throughput bound (llvm-mca's "Block RThroughput"): every execution port busy
             every cycle, as if the out-of-order window were infinite;
  simulated  the cycles per iteration of llvm-mca's cycle simulation of 200 iterations, with the
             CPU's scheduler and retire sizes (latency chains that the window cannot overlap
             show up here), all loads hitting L1.
Each is multiplied by the loop's trip count per formation-step (per robot, pair, edge or once)
and divided by the lanes. Memory beyond L1 is not in either figure: the step's measured cycles
at large B are at least the simulated ones.

Needs perf, llvm-mca (Debian package llvm) and a build with line tables, for example:
  cmake -S . -B /tmp/bprof -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-g
  cmake --build /tmp/bprof -j2 --target bench_envs
  perf record -e cpu-clock -o /tmp/step.perf /tmp/bprof/bench/envs/bench_envs \\
      --benchmark_filter='BM_EnvStep/B:1024/threads:1/tbb:1/isa:1/' --benchmark_min_time=2
  bench/envs/mca_bound.py /tmp/bprof/bench/envs/bench_envs /tmp/step.perf avx2 znver3 3.21
The last two arguments are llvm-mca's -mcpu and the clock in GHz (BM_DependentAddClock of
bench_machine measures it) for the formation-steps per second that 2 cores could reach.
"""
import collections
import re
import subprocess
import sys
import tempfile

import op_mix


def mca(instructions, cpu):
    with tempfile.NamedTemporaryFile("w", suffix=".s") as f:
        f.write("\n".join(instructions) + "\n")
        f.flush()
        out = op_mix.run("llvm-mca", f"-mcpu={cpu}", "-iterations=200", f.name)
    cycles = int(re.search(r"Total Cycles:\s+(\d+)", out).group(1))
    bound = float(re.search(r"Block RThroughput:\s+([0-9.]+)", out).group(1))
    return bound, cycles / 200.0


def main():
    binary, perf_data, isa, cpu, ghz = sys.argv[1:6]
    lanes = {"avx2": 8, "avx512": 16}[isa]
    loops = op_mix.hot_loops(binary, perf_data, isa)
    total = collections.Counter()
    print(f"{'samples':>8} {'line':>5} {'trips':>5} {'bound':>7} {'simulated':>9}  cycles per iteration")
    reg = {"avx2": "ymm", "avx512": "zmm"}[isa]
    for share, line, trips, body in loops:
        if not any(reg in operands for _, op, operands in body):
            # Not a loop over lanes (e.g. a zeroing loop GCC turned into rep stos, once per
            # robot and chunk): its iterations do not cover `lanes` formations each.
            print(f"{share:7.1f}% {line:5d}     -       -         -  (no {reg}: not per lanes)")
            continue
        # Branches are left out: llvm-mca models the body as a loop anyway.
        text = [f"{op} {operands.split('#')[0]}".strip() for _, op, operands in body
                if not op.startswith("j")]
        bound, simulated = mca(text, cpu)
        total["bound"] += bound * trips
        total["simulated"] += simulated * trips
        print(f"{share:7.1f}% {line:5d} {trips:5d} {bound:7.1f} {simulated:9.1f}")
    for name in ("bound", "simulated"):
        per_step = total[name] / lanes
        rate = 2 * float(ghz) * 1e3 / per_step
        print(f"{name}: {total[name]:.0f} cycles per {lanes} formation-steps = {per_step:.1f} per "
              f"formation-step; 2 cores at {ghz} GHz: at most {rate:.0f} M formation-steps/s")


if __name__ == "__main__":
    main()
