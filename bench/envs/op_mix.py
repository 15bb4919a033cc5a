#!/usr/bin/env python3
"""Vector instructions per formation-step of the env step kernel, by kind.

Counts the instructions of the step's hot innermost loops in the disassembly (loops found with
perf samples) and multiplies each by its trip count per formation-step (per robot, per robot pair,
per directed graph edge, or once), from the loop's source line in envs/src/step_kernel_body.h.
The totals are vector instructions per iteration of every loop, that is per 8 formation-steps
(AVX2: 8 lanes) or per 16 (AVX-512); divide by the lanes for instructions per formation-step.

Needs perf and a build with line tables, for example:
  cmake -S . -B /tmp/bprof -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS=-g
  cmake --build /tmp/bprof -j2 --target bench_envs
  perf record -e cpu-clock -o /tmp/step.perf /tmp/bprof/bench/envs/bench_envs \
      --benchmark_filter='BM_EnvStep/B:1024/threads:1/tbb:1/isa:1/' --benchmark_min_time=2
  bench/envs/op_mix.py /tmp/bprof/bench/envs/bench_envs /tmp/step.perf avx2
Defaults: N = 4 robots, ring graph (8 directed edges), the defaults of FormationParams.
"""
import collections
import pathlib
import re
import subprocess
import sys

ROBOTS, DIRECTED_EDGES = 4, 8


def run(*cmd):
    return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout


def phase_lines(body_path):
    """Source line markers of step_chunk's phases and inner loops."""
    marks = {}
    for number, line in enumerate(pathlib.Path(body_path).read_text().splitlines(), 1):
        m = re.match(r"\s*// ([1-5])\. ", line)
        if m and m.group(1) not in marks:
            marks[m.group(1)] = number
        if "for (int j = i + 1; j < n_robots; ++j)" in line and "pairs" not in marks:
            marks["pairs"] = number
        if "inline std::uint64_t step_chunk(" in line and "step_chunk" not in marks:
            marks["step_chunk"] = number
        if "for (int m = first; m < last; ++m)" in line and "edges" not in marks:
            marks["edges"] = number
        if "const float gain_i" in line and "edges_end" not in marks:
            marks["edges_end"] = number
    return marks


def trip_count(line, marks):
    if line < marks["step_chunk"]:  # consensus_fused: one robot's update, called per robot
        return ROBOTS
    if marks["1"] <= line < marks["2"]:
        return ROBOTS
    if marks["2"] <= line < marks["3"]:
        return ROBOTS * (ROBOTS - 1) // 2 if line > marks["pairs"] else ROBOTS
    if marks["3"] <= line < marks["4"]:
        return DIRECTED_EDGES if marks["edges"] < line < marks["edges_end"] else ROBOTS
    if marks["4"] <= line < marks["5"]:
        return ROBOTS
    return 1


def kind(op, operands, reg):
    if re.match(r"vmov(ups|aps|dqu|dqa)", op):
        return "store" if operands.startswith("%" + reg) else "load"
    if op.startswith("vmul"):
        return "multiply"
    if re.match(r"v(div|sqrt)", op):
        return "divide/sqrt"
    if re.match(r"v(cmp|blend|min|max|pcmp)", op):
        return "compare/blend/min/max"
    if re.match(r"v(add|sub|cvt)", op):
        return "add/sub/convert"
    return "logic/integer/other"


def hot_loops(binary, perf_data, isa):
    """(sample share %, source line, trips per formation-step, [(address, op, operands)]) of
    every innermost loop of step_block_<isa> with at least 1% of the samples."""
    func = f"formation::envs::detail::step_block_{isa}"
    body = pathlib.Path(__file__).resolve().parents[2] / "envs/src/step_kernel_body.h"
    marks = phase_lines(body)
    symbols = [l.split() for l in run("nm", "-C", "--size-sort", "-S", binary).splitlines()]
    start, size = next((int(s[0], 16), int(s[1], 16)) for s in symbols if func + "(" in " ".join(s))
    samples = {}
    for l in run("perf", "annotate", "-i", perf_data, "--stdio", "-s", func).splitlines():
        m = re.match(r"\s*([0-9.]+)\s*:\s*([0-9a-f]+):", l)
        if m and float(m.group(1)) > 0:
            samples[int(m.group(2), 16)] = float(m.group(1))
    insns = []
    for l in run("objdump", "-d", "--no-show-raw-insn", binary, f"--start-address={start}",
                 f"--stop-address={start + size}").splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(\S+)\s*(.*)", l)
        if m:
            insns.append((int(m.group(1), 16), m.group(2), m.group(3)))
    loops = []
    for at, op, operands in insns:
        m = re.match(r"([0-9a-f]+)", operands)
        if op.startswith("j") and op != "jmp" and m and int(m.group(1), 16) < at:
            loops.append((int(m.group(1), 16), at))
    innermost = [l for l in loops if not any(o != l and l[0] <= o[0] and o[1] <= l[1] for o in loops)]
    found = []
    for first, last in innermost:
        loop = [x for x in insns if first <= x[0] <= last]
        share = sum(samples.get(x[0], 0.0) for x in loop)
        if share < 1.0:
            continue
        where = run("addr2line", "-i", "-e", binary, hex(loop[len(loop) // 2][0])).splitlines()
        lines = [int(w.rsplit(":", 1)[1].split()[0]) for w in where if "step_kernel_body.h" in w]
        line = lines[0] if lines else 0
        found.append((share, line, trip_count(line, marks), loop))
    return found


def main():
    binary, perf_data, isa = sys.argv[1:4]
    reg = {"avx2": "ymm", "avx512": "zmm"}[isa]
    total = collections.Counter()
    print(f"{'samples':>8} {'line':>5} {'trips':>5} {'insns':>5}  vector instructions by kind")
    for share, line, trips, loop in hot_loops(binary, perf_data, isa):
        kinds = collections.Counter(kind(op, operands, reg) for _, op, operands in loop
                                    if op.startswith("v") and reg in operands)
        for k, v in kinds.items():
            total[k] += v * trips
        print(f"{share:7.1f}% {line:5d} {trips:5d} {len(loop):5d}  {dict(kinds)}")
    alu = sum(v for k, v in total.items() if k not in ("load", "store"))
    lanes = {"avx2": 8, "avx512": 16}[isa]
    print(f"per {lanes} formation-steps (one iteration of every loop):", dict(total))
    print(f"vector ALU instructions per {lanes} formation-steps: {alu} (plus {total['load']} loads,"
          f" {total['store']} stores); {alu / lanes:.1f} per formation-step")


if __name__ == "__main__":
    main()
