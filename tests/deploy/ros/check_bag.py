#!/usr/bin/python3
"""Checks a rosbag of the deploy nodes (Debian's python3 rosbag API).

  check_bag.py commands BAG --v-max V --omega-max W --accel-max A --alpha-max B --period T
      every Twist on /robotK/RosAria/cmd_vel: finite, only linear.x and angular.z non-zero,
      |v| <= V, |w| <= W, consecutive |dv| <= A*T and |dw| <= B*T (the gate's per-tick ramp). After
      a silence longer than RosAria's 0.6 s cmd_vel watchdog (a node restarted), the robot has
      been stopped and the first command recorded is not compared with the one before: the
      recorder connects to a new node only after its first few commands.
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
  check_bag.py faults BAG --log LOG --period T --margin M [--recover R] [--min-flood-rate H]
                      [--max-gap G]
      against hostile_publisher.py's LOG, for every robot a bad message concerns:
      - sparse bad messages: of the first two commands recorded after it was sent, one is zero
        (the first may have been computed before the message arrived: one command in flight)
        and no later than 2 T + M after it; then a non-zero command within R and before the next
        bad message; every sparse phase hit a robot that was moving;
      - bad floods: only zero commands after the first two, a non-zero one within R of the end;
      - good floods: only non-zero commands;
      - floods: at least H messages per second sent, and the robot's commands keep coming (at
        least 80 % of the ticks, no gap over G, default RosAria's 0.6 s cmd_vel watchdog): the
        control loop is not starved.
  check_bag.py rejoin BAG --robot K --killed-at T1 --restarted-at T2 --timeout T0 --period T
                      --margin M --within S
      robot K's node was SIGKILLed at T1 and restarted at T2 (wall-clock s): every other robot
      moved before T1, sends only zeros from T1 + T0 + T + M until T2, and every robot (K too)
      sends non-zero commands again within S of T2.
Prints one line per check; exit code 1 on the first failed check.
"""
import argparse
import bisect
import json
import math
import os
import sys

import rosbag

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "tools"))
from deploy_bag import (DEFAULT_HAND_OFFSET, DEFAULT_OFFSETS, DEFAULT_REFERENCE,  # noqa: E402
                        complete_pose_sets, desired_positions, hand_point, parse_offsets,
                        parse_reference, poses, twists)


ROSARIA_CMD_TIMEOUT_S = 0.6  # RosAria stops the robot after this long without a cmd_vel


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
        last_t = None
        moving = 0
        for t, m in seq:
            if last_t is not None and t - last_t > ROSARIA_CMD_TIMEOUT_S:
                last = None
            last_t = t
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


def is_zero(m):
    return (m.linear.x, m.angular.z) == (0.0, 0.0)


def check_faults(bag, a):
    with open(a.log) as f:
        log = json.load(f)
    cmds = twists(bag)
    times = {k: [t for t, _ in seq] for k, seq in cmds.items()}
    affected = sorted({k for p in log["phases"] for k in p["affects"]})
    for k in affected:
        if k not in cmds:
            fail("robot%d: no commands in the bag" % k)
    print("ok: hostile log of seed %d: %d phases, %d sparse bad messages"
          % (log["seed"], len(log["phases"]), len(log["faults"])))
    deadline = 2 * a.period + a.margin
    # Every event that concerns robot k, in time order: recovery from one must come before the next.
    events = {k: sorted([f["t"] for f in log["faults"] if k in f["affects"]] +
                        [p["start"] for p in log["phases"] if k in p["affects"]]) for k in affected}
    problems = []  # every failed check: a fuzz run shows all it found, not only the first
    hits = {}  # phase: its bad messages that reached at least one moving robot
    worst_zero, worst_recovery = 0.0, 0.0

    def cmd(m):
        return "(%.4f, %.4f)" % (m.linear.x, m.angular.z)

    for f in log["faults"]:
        hit = False
        for k in f["affects"]:
            seq, ts = cmds[k], times[k]
            i = bisect.bisect_right(ts, f["t"])
            what = "robot%d: bad message %s (phase %s) at %.3f" % (k, f["fault"], f["phase"], f["t"])
            if i + 1 >= len(seq):
                problems.append(what + ": fewer than two commands after it")
                continue
            zero = next((j for j in (i, i + 1) if is_zero(seq[j][1])), None)
            if zero is None:
                problems.append("%s: the first two commands after it, %.3f s and %.3f s later, are "
                                "%s and %s" % (what, ts[i] - f["t"], ts[i + 1] - f["t"],
                                               cmd(seq[i][1]), cmd(seq[i + 1][1])))
                continue
            delay = ts[zero] - f["t"]
            if delay > deadline:
                problems.append("%s: the zero came %.3f s later (limit 2 x %.2f + %.2f s)"
                                % (what, delay, a.period, a.margin))
            worst_zero = max(worst_zero, delay)
            hit = hit or (i > 0 and not is_zero(seq[i - 1][1]))
            ev = events[k]
            until = min([f["t"] + a.recover] + ev[bisect.bisect_right(ev, f["t"]):][:1])
            moving = next((t for t, m in seq[zero + 1:] if not is_zero(m)), None)
            if moving is None or moving > until:
                problems.append("%s: no non-zero command within %.3f s after it (before the next "
                                "bad message, at most %.2f s)" % (what, until - f["t"], a.recover))
                continue
            worst_recovery = max(worst_recovery, moving - f["t"])
        hits[f["phase"]] = hits.get(f["phase"], 0) + hit
    for p in log["phases"]:
        if p["kind"] == "sparse":
            if hits.get(p["name"], 0) == 0:
                problems.append("phase %s: no bad message reached a moving robot; it proved "
                                "nothing" % p["name"])
            else:
                print("ok: phase %s: %d bad messages, %d of them reached a moving robot"
                      % (p["name"], p["sent"], hits[p["name"]]))
            continue
        if p["rate_hz"] < a.min_flood_rate:
            problems.append("phase %s: the flood ran at %.0f Hz (< %.0f Hz): too loaded a machine "
                            "to flood" % (p["name"], p["rate_hz"], a.min_flood_rate))
        for k in p["affects"]:
            seq = [(t, m) for t, m in cmds[k] if p["start"] < t <= p["end"]]
            found = len(problems)
            ticks = (p["end"] - p["start"]) / a.period
            if len(seq) < 0.8 * ticks:
                problems.append("phase %s: robot%d sent %d commands in %.2f s (< 80 %% of %.0f "
                                "ticks): starved" % (p["name"], k, len(seq), p["end"] - p["start"],
                                                     ticks))
            stamps = [p["start"]] + [t for t, _ in seq] + [p["end"]]
            gap = max(b - c for b, c in zip(stamps[1:], stamps[:-1]))
            if gap > a.max_gap:
                problems.append("phase %s: robot%d sent no command for %.3f s (limit %.3f s): "
                                "starved" % (p["name"], k, gap, a.max_gap))
            if p["kind"] == "flood_bad":
                late = [(t, m) for t, m in seq[2:] if not is_zero(m)]
                if late:
                    problems.append("phase %s: robot%d sent %s %.3f s into the bad flood"
                                    % (p["name"], k, cmd(late[0][1]), late[0][0] - p["start"]))
                moving = next((t for t, m in cmds[k] if t > p["end"] and not is_zero(m)), None)
                if moving is None or moving > p["end"] + a.recover:
                    problems.append("phase %s: robot%d did not move again within %.2f s of the "
                                    "flood's end" % (p["name"], k, a.recover))
                else:
                    worst_recovery = max(worst_recovery, moving - p["end"])
            else:
                zeros = [t for t, m in seq if is_zero(m)]
                if zeros:
                    problems.append("phase %s: robot%d sent zero %.3f s into a flood of good data"
                                    % (p["name"], k, zeros[0] - p["start"]))
            if len(problems) == found:
                print("ok: phase %s (%d messages at %.0f Hz): robot%d sent %d commands, %s; the "
                      "longest gap %.3f s" % (p["name"], p["sent"], p["rate_hz"], k, len(seq),
                                              "zero after the first two" if p["kind"] == "flood_bad"
                                              else "all non-zero", gap))
    if problems:
        for line in problems[:100]:
            print("FAIL: " + line)
        fail("%d failed checks (seed %d)%s" % (len(problems), log["seed"],
                                               "; the first 100 shown" if len(problems) > 100 else ""))
    print("ok: zero at most %.3f s after a bad message (limit %.3f s); moving again at most "
          "%.3f s after it (limit %.2f s)" % (worst_zero, deadline, worst_recovery, a.recover))


def check_rejoin(bag, a):
    cmds = twists(bag)
    if a.robot not in cmds or len(cmds) < 2:
        fail("robot%d and its peers: commands of robots %s in the bag" % (a.robot, sorted(cmds)))
    t1, t2 = a.killed_at, a.restarted_at
    stop_by = t1 + a.timeout + a.period + a.margin
    if t2 < stop_by + 0.5:
        fail("restart %.2f s after the kill: too soon to see the peers stop" % (t2 - t1))
    for k, seq in sorted(cmds.items()):
        after = [(t, m) for t, m in seq if t > t2]
        moving = next((t for t, m in after if not is_zero(m)), None)
        if moving is None or moving > t2 + a.within:
            fail("robot%d: no non-zero command within %.1f s of robot%d's restart" % (k, a.within, a.robot))
        if k == a.robot:
            during = [t for t, _ in seq if t1 + 0.05 < t <= t2]
            if during:
                fail("robot%d: a command %.3f s after its SIGKILL" % (k, during[0] - t1))
            print("ok: robot%d: silent from its SIGKILL to its restart, moving %.2f s after the "
                  "restart" % (k, moving - t2))
            continue
        if not any(not is_zero(m) for t, m in seq if t1 - 1.0 <= t <= t1):
            fail("robot%d: not moving in the second before robot%d's SIGKILL" % (k, a.robot))
        away = [(t, m) for t, m in seq if stop_by <= t <= t2]
        if not away:
            fail("robot%d: no commands while robot%d was away" % (k, a.robot))
        moved = [t for t, m in away if not is_zero(m)]
        if moved:
            fail("robot%d: non-zero command %.3f s after robot%d's SIGKILL (zero from %.3f s)"
                 % (k, moved[0] - t1, a.robot, stop_by - t1))
        print("ok: robot%d: only zeros from %.2f s after robot%d's SIGKILL to its restart (%d "
              "commands), moving again %.2f s after the restart"
              % (k, stop_by - t1, a.robot, len(away), moving - t2))


def main():
    p = argparse.ArgumentParser()
    p.add_argument("check", choices=["commands", "formation", "watchdog", "peer", "shutdown",
                                      "faults", "rejoin"])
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
    p.add_argument("--log", help="hostile_publisher.py's log (faults)")
    p.add_argument("--recover", type=float, default=1.0)
    p.add_argument("--min-flood-rate", type=float, default=500.0)
    p.add_argument("--max-gap", type=float, default=0.6)
    p.add_argument("--killed-at", type=float)
    p.add_argument("--restarted-at", type=float)
    a = p.parse_args()
    with rosbag.Bag(a.bag) as bag:
        {"commands": check_commands, "formation": check_formation,
         "watchdog": check_watchdog, "peer": check_peer, "shutdown": check_shutdown,
         "faults": check_faults, "rejoin": check_rejoin}[a.check](bag, a)


if __name__ == "__main__":
    main()
