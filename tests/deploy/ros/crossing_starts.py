#!/usr/bin/python3
"""Seeded random start poses whose straight paths to the formation slots cross.

  crossing_starts.py SEED [--offsets "x,y;..."] [--half-width H] [--min-distance D]
      prints the fleet's initial_poses ("[x1, y1, theta1, x2, ...]", the launch file's format)
      and, on stderr, which paths cross.

Positions are uniform in [-H, H]^2 and headings uniform in [-pi, pi), drawn from
random.Random(SEED) (Python's Mersenne Twister: the same SEED gives the same start on every
Python 3). A draw is kept when every pair of axle centres is at least D apart, every robot starts
at least 1 m from its slot, and the straight segments from at least two robots' starts to their
slots cross (so the robots must pass each other); otherwise the next draw from the same stream
is tried.
"""
import argparse
import math
import random
import sys


def cross(p, q, r):
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def segments_cross(a, b, c, d):
    """Proper intersection of segments ab and cd."""
    return (cross(a, b, c) * cross(a, b, d) < 0) and (cross(c, d, a) * cross(c, d, b) < 0)


def draw(seed, slots, half_width, min_distance, attempts=100000):
    rng = random.Random(seed)
    n = len(slots)
    for _ in range(attempts):
        starts = [(rng.uniform(-half_width, half_width), rng.uniform(-half_width, half_width),
                   rng.uniform(-math.pi, math.pi)) for _ in range(n)]
        if any(math.dist(starts[i][:2], starts[j][:2]) < min_distance
               for i in range(n) for j in range(i + 1, n)):
            continue
        if any(math.dist(starts[i][:2], slots[i]) < 1.0 for i in range(n)):
            continue
        crossing = [(i + 1, j + 1) for i in range(n) for j in range(i + 1, n)
                    if segments_cross(starts[i][:2], slots[i], starts[j][:2], slots[j])]
        if crossing:
            return starts, crossing
    sys.exit("crossing_starts.py: no start found in %d draws" % attempts)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("seed", type=int)
    p.add_argument("--offsets", default="1.5,1.5;-1.5,1.5;1.5,-1.5;-1.5,-1.5")
    p.add_argument("--half-width", type=float, default=3.0)
    p.add_argument("--min-distance", type=float, default=0.6)
    a = p.parse_args()
    slots = [tuple(float(c) for c in f.split(",")) for f in a.offsets.split(";")]
    starts, crossing = draw(a.seed, slots, a.half_width, a.min_distance)
    print("[" + ",  ".join("%.3f, %.3f, %.3f" % s for s in starts) + "]")
    print("seed %d: paths of robots %s cross" % (a.seed, ", ".join("%d-%d" % c for c in crossing)),
          file=sys.stderr)


if __name__ == "__main__":
    main()
