#!/usr/bin/python3
"""Checks formation_viz's markers in a rosbag of /formation/markers and the topics it draws
(/robotK/RosAria/pose, /robotK/formation/state):

  check_markers.py BAG --frame F --robots N --offsets "x,y;..." --hand-offset D
                   --trail-length L --trail-spacing S --timeout T [--dropped K]
                   [--topic /formation/markers] [--origins "x,y,theta;..."]

  - markers arrive on the topic (at least 20 arrays), every one in frame F with the known
    namespaces;
  - each robot's body marker is one of its odometry poses moved into the world frame by its
    origin (--origins, default zero; position and heading to 1e-9), at most 0.3 s older than its
    newest one in the bag, its hand point d ahead of it;
  - each estimate marker is one of the robot's formation/state estimates ([5..7]) of the last
    0.5 s, and its slot lies at the robot's offset f_i from it, turned by the estimate's heading;
  - each robot's trail grows to L points and never beyond, fades (alpha rising to 1), and its
    newest point lies within S of the hand point;
  - robot K (--dropped), whose odometry stops, has no body marker from T + 0.3 s after its last
    pose.
Prints one line per check; exit code 1 on the first failed check.
"""
import argparse
import math
import os
import sys

import rosbag

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "tools"))
from deploy_bag import (DEFAULT_OFFSETS, parse_offsets, parse_reference, poses,  # noqa: E402
                        states, yaw_of)

NAMESPACES = {"body", "heading", "hand", "slot", "estimate", "trail"}
RECENT = 0.5  # s: an estimate marker shows a broadcast of at most this age (10 Hz, bag timing)
LAG = 0.3  # s: formation_viz's newest pose may trail the recorder's by this much


def fail(message):
    print("FAIL: " + message)
    sys.exit(1)


def world(origin, x, y, theta):
    """An odometry pose in the world frame: `origin` is the odometry frame's pose there."""
    ox, oy, ot = origin
    return (ox + math.cos(ot) * x - math.sin(ot) * y, oy + math.sin(ot) * x + math.cos(ot) * y,
            math.remainder(ot + theta, 2 * math.pi))


def recent(seq, t):
    """The entries of [(bag time, ...)] received within RECENT s before t (and just after it:
    the recorder and formation_viz receive a message independently)."""
    return [e for e in seq if t - RECENT <= e[0] <= t + 0.2]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("bag")
    p.add_argument("--frame", required=True)
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--offsets", default=DEFAULT_OFFSETS)
    p.add_argument("--hand-offset", type=float, required=True)
    p.add_argument("--trail-length", type=int, required=True)
    p.add_argument("--trail-spacing", type=float, default=0.02)
    p.add_argument("--timeout", type=float, default=1.0)
    p.add_argument("--dropped", type=int, default=0)
    p.add_argument("--topic", default="/formation/markers")
    p.add_argument("--origins", default="")
    a = p.parse_args()
    offsets = parse_offsets(a.offsets)
    origins = [parse_reference(o) for o in a.origins.split(";")] if a.origins else [(0.0, 0.0, 0.0)] * a.robots
    if len(origins) != a.robots:
        fail("--origins gives %d origins for %d robots" % (len(origins), a.robots))
    with rosbag.Bag(a.bag) as bag:
        arrays = [(t.to_sec(), msg) for _, msg, t in bag.read_messages(topics=[a.topic])]
        pose_by_robot = {k: [(bt,) + world(origins[k - 1], x, y, th) for _, bt, x, y, th in seq]
                         for k, seq in poses(bag).items() if 1 <= k <= a.robots}
        state_by_robot = states(bag)
    if len(arrays) < 20:
        fail("%d marker arrays on %s (expected at least 20)" % (len(arrays), a.topic))
    robots = range(1, a.robots + 1)
    if sorted(pose_by_robot) != list(robots) or sorted(state_by_robot) != list(robots):
        fail("poses of robots %s and states of robots %s in the bag, expected 1..%d"
             % (sorted(pose_by_robot), sorted(state_by_robot), a.robots))
    print("ok: %d marker arrays on %s over %.1f s" % (len(arrays), a.topic, arrays[-1][0] - arrays[0][0]))

    counts = {ns: 0 for ns in NAMESPACES}
    trail_sizes = {k: [] for k in robots}
    last_pose = pose_by_robot[a.dropped][-1][0] if a.dropped else None
    dropped_after = 0
    for t, array in arrays:
        by_key = {}
        for m in array.markers:
            if m.header.frame_id != a.frame:
                fail("marker %s/%d in frame '%s', expected '%s'" % (m.ns, m.id, m.header.frame_id, a.frame))
            if m.ns not in NAMESPACES or not 0 <= m.id < a.robots:
                fail("unknown marker %s/%d" % (m.ns, m.id))
            by_key[(m.ns, m.id + 1)] = m
            counts[m.ns] += 1
        for k in robots:
            body, hand = by_key.get(("body", k)), by_key.get(("hand", k))
            # As for the estimates below: nothing to compare with before the recorder's first pose.
            if body is not None and pose_by_robot[k][0][0] <= t:
                bx, by, byaw = body.pose.position.x, body.pose.position.y, yaw_of(body.pose.orientation)
                # The latest pose formation_viz has: within a few pose cycles of the recorder's,
                # and up to its timeout old once the robot's odometry stopped.
                window = [e for e in pose_by_robot[k] if t - a.timeout - 0.3 <= e[0] <= t + 0.2]
                matches = [pt for pt, x, y, th in window
                           if abs(bx - x) <= 1e-9 and abs(by - y) <= 1e-9
                           and abs(math.remainder(byaw - th, 2 * math.pi)) <= 1e-9]
                newest = max([pt for pt, _, _, _ in pose_by_robot[k] if pt <= t], default=None)
                if not matches or (newest is not None and max(matches) < newest - LAG):
                    fail("robot%d: body marker (%.4f, %.4f, %.4f) at bag time %.3f is none of its "
                         "poses of the %.1f s before its newest one" % (k, bx, by, byaw, t, LAG))
                if hand is None:
                    fail("robot%d: a body marker without a hand marker" % k)
                hx, hy = bx + a.hand_offset * math.cos(byaw), by + a.hand_offset * math.sin(byaw)
                if math.hypot(hand.pose.position.x - hx, hand.pose.position.y - hy) > 1e-4:
                    fail("robot%d: hand marker (%.4f, %.4f), expected (%.4f, %.4f) (d = %.3f m)"
                         % (k, hand.pose.position.x, hand.pose.position.y, hx, hy, a.hand_offset))
                if last_pose is not None and k == a.dropped and t > last_pose + a.timeout + 0.3:
                    fail("robot%d: body marker at %.2f s after its last pose (timeout %.2f s)"
                         % (k, t - last_pose, a.timeout))
            elif k == a.dropped and last_pose is not None and t > last_pose + a.timeout + 0.3:
                dropped_after += 1
            estimate = by_key.get(("estimate", k))
            # Before the recorder's first broadcast of robot k there is nothing to compare with:
            # its subscription may connect after formation_viz's and miss the first messages.
            recorded = bool(state_by_robot[k]) and state_by_robot[k][0][0] <= t
            if estimate is not None and recorded:
                ex, ey = estimate.pose.position.x, estimate.pose.position.y
                eyaw = yaw_of(estimate.pose.orientation)
                if not any(abs(ex - d[5]) <= 1e-9 and abs(ey - d[6]) <= 1e-9
                           and abs(math.remainder(eyaw - d[7], 2 * math.pi)) <= 1e-6
                           for _, d in recent(state_by_robot[k], t)):
                    fail("robot%d: estimate marker (%.4f, %.4f, %.4f) at bag time %.3f is none of "
                         "its broadcasts of the last %.1f s" % (k, ex, ey, eyaw, t, RECENT))
                slot = by_key.get(("slot", k))
                if slot is None:
                    fail("robot%d: an estimate marker without a slot marker" % k)
                dx, dy = slot.pose.position.x - ex, slot.pose.position.y - ey
                fx = math.cos(eyaw) * dx + math.sin(eyaw) * dy
                fy = -math.sin(eyaw) * dx + math.cos(eyaw) * dy
                want = offsets[k - 1]
                if math.hypot(fx - want[0], fy - want[1]) > 1e-3:
                    fail("robot%d: slot at offset (%.4f, %.4f) from its estimate, expected (%.4f, %.4f)"
                         % (k, fx, fy, want[0], want[1]))
            trail = by_key.get(("trail", k))
            if trail is not None:
                n = len(trail.points)
                if n > a.trail_length or len(trail.colors) != n:
                    fail("robot%d: trail of %d points and %d colours (bound %d)"
                         % (k, n, len(trail.colors), a.trail_length))
                alphas = [c.a for c in trail.colors]
                if any(alphas[j] >= alphas[j + 1] for j in range(n - 1)) or abs(alphas[-1] - 1.0) > 1e-6:
                    fail("robot%d: trail alphas %s do not rise to 1" % (k, alphas))
                if hand is not None and body is not None:
                    newest = trail.points[-1]
                    gap = math.hypot(newest.x - hand.pose.position.x, newest.y - hand.pose.position.y)
                    if gap > a.trail_spacing + 1e-5:
                        fail("robot%d: newest trail point %.4f m from the hand point (spacing %.3f m)"
                             % (k, gap, a.trail_spacing))
                trail_sizes[k].append(n)
    for ns in sorted(NAMESPACES):
        if counts[ns] == 0:
            fail("no '%s' markers" % ns)
    print("ok: every marker in frame '%s'; %s" % (a.frame, ", ".join("%d %s" % (counts[ns], ns) for ns in sorted(counts))))
    print("ok: every body marker is one of its robot's poses (origins %s), every hand point %.3f m ahead of it"
          % (a.origins or "zero", a.hand_offset))
    print("ok: every estimate marker is one of its robot's broadcasts, every slot at its offset from it")
    for k in robots:
        sizes = trail_sizes[k]
        if not sizes or sizes[0] >= max(sizes) or max(sizes) != a.trail_length:
            fail("robot%d: trail sizes %s... (expected to grow to %d)" % (k, sizes[:30], a.trail_length))
    print("ok: every trail grows from %s points to its bound %d and fades to alpha 1"
          % ("/".join(str(trail_sizes[k][0]) for k in robots), a.trail_length))
    if a.dropped:
        if dropped_after == 0:
            fail("robot%d: the bag ends before its body marker could time out" % a.dropped)
        print("ok: robot%d: no body marker in the %d arrays from %.2f s after its last pose"
              % (a.dropped, dropped_after, a.timeout + 0.3))


if __name__ == "__main__":
    main()
