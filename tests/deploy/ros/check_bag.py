#!/usr/bin/python3
"""Checks a rosbag of the deploy nodes (Debian's python3 rosbag API).

  check_bag.py commands BAG --v-max V --omega-max W --accel-max A --alpha-max B --period T
      every Twist on /robotK/RosAria/cmd_vel: finite, only linear.x and angular.z non-zero,
      |v| <= V, |w| <= W, consecutive |dv| <= A*T and |dw| <= B*T (the gate's per-tick ramp).
  check_bag.py formation BAG --offsets "x,y;..." --hand-offset D --reference x,y,theta
               --max-error E --within S --min-distance R [--final-window W]
      from the first pose: mean hand-point formation error <= E by S seconds and at the end
      (the mean over the last W seconds; W = 0: the last pose set), no two axle centres closer
      than R at any common pose stamp. Prints "summary: final F m, reached T s, min distance D m"
      before the checks, so a failed run still reports its figures.
  check_bag.py watchdog BAG --robot K --timeout T0 --period T --margin M
      after robot K's last pose: a zero command within T0 + T + M, and only zeros after it;
      non-zero commands before the pose stopped (it was moving).
  check_bag.py peer BAG --robot K --peer J --timeout T0 --period T --margin M
      robot K (a graph neighbour of J) sends only zeros from T0 + T + M after J went silent.
  check_bag.py shutdown BAG --robot K
      robot K's last command is zero, and it sent non-zero ones before.
Prints one line per check; exit code 1 on the first failed check.
"""
import argparse
import math
import os
import sys

import rosbag

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "tools"))
from deploy_bag import (DEFAULT_HAND_OFFSET, DEFAULT_OFFSETS, DEFAULT_REFERENCE,  # noqa: E402
                        complete_pose_sets, desired_positions, hand_point, parse_offsets,
                        parse_reference, poses, twists)


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def check_commands(bag, a):
    cmds = twists(bag)
    if len(cmds) == 0:
        fail("no cmd_vel messages in the bag")
    total = 0
    tol = 1e-9
    for k, seq in sorted(cmds.items()):
        last = None
        moving = 0
        for t, m in seq:
            values = [m.linear.x, m.linear.y, m.linear.z, m.angular.x, m.angular.y, m.angular.z]
            if not all(math.isfinite(x) for x in values):
                fail("robot%d: non-finite command at %.3f: %s" % (k, t, values))
            if any(x != 0.0 for x in values[1:5]):
                fail("robot%d: command with components other than linear.x, angular.z: %s" % (k, values))
            v, w = m.linear.x, m.angular.z
            if abs(v) > a.v_max + tol or abs(w) > a.omega_max + tol:
                fail("robot%d: |v| = %.4f or |w| = %.4f beyond %.3f, %.3f" % (k, abs(v), abs(w), a.v_max, a.omega_max))
            if last is not None:
                dv, dw = abs(v - last[0]), abs(w - last[1])
                # A zero forced by the watchdog may drop to rest at once; every other change ramps.
                if (v, w) != (0.0, 0.0) and (dv > a.accel_max * a.period + tol or dw > a.alpha_max * a.period + tol):
                    fail("robot%d: step dv = %.4f, dw = %.4f beyond %.3f, %.3f per tick at %.3f"
                         % (k, dv, dw, a.accel_max * a.period, a.alpha_max * a.period, t))
            moving += (v, w) != (0.0, 0.0)
            last = (v, w)
        total += len(seq)
        print("ok: robot%d: %d commands (%d non-zero), all within |v| <= %.3f, |w| <= %.3f, "
              "|dv| <= %.3f, |dw| <= %.3f per tick" % (k, len(seq), moving, a.v_max, a.omega_max,
                                                      a.accel_max * a.period, a.alpha_max * a.period))
    print("ok: %d commands checked" % total)


def check_formation(bag, a):
    offsets = parse_offsets(a.offsets)
    desired = desired_positions(offsets, parse_reference(a.reference))
    ps = poses(bag)
    n = len(offsets)
    if sorted(ps) != list(range(1, n + 1)):
        fail("poses of robots %s in the bag, expected 1..%d" % (sorted(ps), n))
    stamps, by_stamp = complete_pose_sets(ps, n)
    if len(stamps) < 10:
        fail("only %d complete pose sets" % len(stamps))
    t0 = stamps[0]
    min_d, min_at = float("inf"), None
    reached = None
    errors = []
    for s in stamps:
        d = by_stamp[s]
        e = 0.0
        for i in range(n):
            hx, hy = hand_point(*d[i + 1], a.hand_offset)
            e += math.hypot(hx - desired[i][0], hy - desired[i][1])
        e /= n
        errors.append((s - t0, e))
        if reached is None and e <= a.max_error:
            reached = s - t0
        for i in range(1, n + 1):
            for j in range(i + 1, n + 1):
                dist = math.hypot(d[i][0] - d[j][0], d[i][1] - d[j][1])
                if dist < min_d:
                    min_d, min_at = dist, (s - t0, i, j)
    t_end = errors[-1][0]
    tail = [e for t, e in errors if t >= t_end - a.final_window]
    final = sum(tail) / len(tail)
    print("summary: final %.3f m, reached %s s, min distance %.3f m"
          % (final, "never" if reached is None else "%.1f" % reached, min_d))
    print("ok: %d pose sets over %.1f s; start error %.3f m" % (len(stamps), stamps[-1] - t0, errors[0][1]))
    for t_mark in (5, 10, 15, 20, 25, 30, 35, 40):
        near = [e for t, e in errors if abs(t - t_mark) < 0.06]
        if near:
            print("    error at %2d s: %.3f m" % (t_mark, near[0]))
    if reached is None or reached > a.within:
        fail("mean formation error never <= %.3f m within %.1f s (minimum %.3f m)"
             % (a.max_error, a.within, min(e for _, e in errors)))
    if final > a.max_error:
        fail("mean formation error %.3f m at the end of the run (last %.1f s; > %.3f m)"
             % (final, a.final_window, a.max_error))
    print("ok: mean formation error <= %.3f m after %.1f s (limit %.1f s); %.3f m at the end "
          "(last %.1f s)" % (a.max_error, reached, a.within, final, a.final_window))
    if min_d < a.min_distance:
        fail("robots %d and %d came %.3f m close at %.1f s (< %.2f m)" % (min_at[1], min_at[2], min_d, min_at[0], a.min_distance))
    print("ok: minimum axle distance %.3f m (robots %d, %d at %.1f s) >= %.2f m"
          % (min_d, min_at[1], min_at[2], min_at[0], a.min_distance))


def check_watchdog(bag, a):
    ps = poses(bag).get(a.robot, [])
    cmds = twists(bag, a.robot).get(a.robot, [])
    if not ps or not cmds:
        fail("robot%d: %d poses and %d commands in the bag" % (a.robot, len(ps), len(cmds)))
    t_last = ps[-1][1]
    if cmds[-1][0] < t_last + a.timeout + a.period + a.margin + 0.5:
        fail("robot%d: the bag ends %.2f s after the last pose; too short to see the watchdog"
             % (a.robot, cmds[-1][0] - t_last))
    before = [m for t, m in cmds if t <= t_last]
    if not any((m.linear.x, m.angular.z) != (0.0, 0.0) for m in before):
        fail("robot%d: never moved before its pose stopped" % a.robot)
    deadline = t_last + a.timeout + a.period + a.margin
    first_zero = None
    for t, m in cmds:
        if t <= t_last:
            continue
        zero = (m.linear.x, m.angular.z) == (0.0, 0.0)
        if zero and first_zero is None:
            first_zero = t
        if t > deadline and not zero:
            fail("robot%d: non-zero command %.3f s after the last pose (deadline %.3f s)"
                 % (a.robot, t - t_last, deadline - t_last))
    if first_zero is None or first_zero > deadline:
        fail("robot%d: no zero command within %.3f s of the last pose" % (a.robot, deadline - t_last))
    print("ok: robot%d: last pose at bag time %.3f; first zero command %.3f s later "
          "(timeout %.2f s + period %.2f s + margin %.2f s = %.3f s); only zeros after it"
          % (a.robot, t_last, first_zero - t_last, a.timeout, a.period, a.margin, deadline - t_last))


def check_peer(bag, a):
    """Robot a.robot stops within peer timeout + period + margin of robot a.peer's last message."""
    peer = twists(bag, a.peer).get(a.peer, [])
    cmds = twists(bag, a.robot).get(a.robot, [])
    if not peer or not cmds:
        fail("robot%d / robot%d: no commands in the bag" % (a.peer, a.robot))
    t_gone = peer[-1][0]  # the peer's final zero: its last broadcast was no later than this
    deadline = t_gone + a.timeout + a.period + a.margin
    if cmds[-1][0] < deadline + 0.5:
        fail("robot%d: the bag ends too soon after robot%d stopped" % (a.robot, a.peer))
    late = [(t, m) for t, m in cmds if t > deadline and (m.linear.x, m.angular.z) != (0.0, 0.0)]
    if late:
        fail("robot%d: non-zero command %.3f s after robot%d went silent (deadline %.3f s)"
             % (a.robot, late[0][0] - t_gone, a.peer, deadline - t_gone))
    if not any((m.linear.x, m.angular.z) != (0.0, 0.0) for t, m in cmds if t <= t_gone):
        fail("robot%d: never moved before robot%d went silent" % (a.robot, a.peer))
    print("ok: robot%d: only zero commands from %.3f s after its neighbour robot%d went silent "
          "(peer timeout %.2f s + period %.2f s + margin %.2f s)"
          % (a.robot, deadline - t_gone, a.peer, a.timeout, a.period, a.margin))


def check_shutdown(bag, a):
    cmds = twists(bag, a.robot).get(a.robot, [])
    if not cmds:
        fail("robot%d: no commands in the bag" % a.robot)
    last = cmds[-1][1]
    if (last.linear.x, last.angular.z) != (0.0, 0.0):
        fail("robot%d: last command is (%.4f, %.4f), not zero" % (a.robot, last.linear.x, last.angular.z))
    if not any((m.linear.x, m.angular.z) != (0.0, 0.0) for _, m in cmds):
        fail("robot%d: never moved, the final zero proves nothing" % a.robot)
    print("ok: robot%d: %d commands, the last one (bag time %.3f) is zero" % (a.robot, len(cmds), cmds[-1][0]))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("check", choices=["commands", "formation", "watchdog", "peer", "shutdown"])
    p.add_argument("bag")
    p.add_argument("--v-max", type=float, default=0.7)
    p.add_argument("--omega-max", type=float, default=1.0)
    p.add_argument("--accel-max", type=float, default=1.0)
    p.add_argument("--alpha-max", type=float, default=2.0)
    p.add_argument("--period", type=float, default=0.1)
    p.add_argument("--offsets", default=DEFAULT_OFFSETS)
    p.add_argument("--hand-offset", type=float, default=DEFAULT_HAND_OFFSET)
    p.add_argument("--reference", default=DEFAULT_REFERENCE)
    p.add_argument("--max-error", type=float, default=0.15)
    p.add_argument("--within", type=float, default=40.0)
    p.add_argument("--min-distance", type=float, default=0.4)
    p.add_argument("--final-window", type=float, default=0.0)
    p.add_argument("--robot", type=int, default=1)
    p.add_argument("--peer", type=int, default=1)
    p.add_argument("--timeout", type=float, default=0.5)
    p.add_argument("--margin", type=float, default=0.1)
    a = p.parse_args()
    with rosbag.Bag(a.bag) as bag:
        {"commands": check_commands, "formation": check_formation,
         "watchdog": check_watchdog, "peer": check_peer, "shutdown": check_shutdown}[a.check](bag, a)


if __name__ == "__main__":
    main()
