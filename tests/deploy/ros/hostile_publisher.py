#!/usr/bin/python3
"""A seeded fuzzing publisher for the deploy nodes (Debian's python3 rospy).

  hostile_publisher.py --seed S --robots N --pose-robot P --state-robot Q --frame F --log LOG

It is robot P's only odometry source: it relays the simulated fleet's /robotP/RosAria/pose to
/robotP/hostile/pose (the node's RosAria/pose is remapped there), and it is a second publisher on
robot Q's /robotQ/formation/state next to robot Q's own node. After every robot has sent a non-zero
command it runs its phases, each followed by 1.5 s of good data only:

  odom_values, odom_stamps, odom_frames, state_layout   sparse: one bad message of each kind, in
      a seeded order, 0.35-0.6 s apart, each 25-60 ms after a good message on the same topic (so
      that the node's one-message subscriber queue never swaps it for a good one);
  flood_good_odom, flood_good_state   1 kHz of good messages for 2 s (odometry restamped, robot Q's
      latest state repeated);
  flood_bad_odom, flood_bad_state     1 kHz of bad messages of seeded kinds for 2 s, interleaved
      with the good data that keeps flowing (the fleet's odometry, robot Q's broadcasts).

Bad odometry concerns robot P; a bad formation/state of robot Q concerns every other robot. When
the phases are done it writes LOG (JSON: the seed, each phase with its start, end, affected robots
and flood rate, each sparse bad message with its send time) and keeps relaying until SIGTERM.
Times are wall-clock seconds, the clock rosbag stamps its records with (no sim time).
"""
import argparse
import copy
import json
import os
import random
import sys
import threading
import time

import rospy
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray

NAN = float("nan")
INF = float("inf")
GAP_S = 1.5
FLOOD_S = 2.0
FLOOD_HZ = 1000.0

ODOM_VALUE_FAULTS = ["x_nan", "y_inf", "z_nan", "x_1e9", "y_-1e30", "x_1e300", "q_w_nan",
                     "q_inf_with_finite_yaw", "q_zero", "q_not_unit"]
ODOM_STAMP_FAULTS = ["stamp_older", "stamp_repeated", "stamp_5s_old", "stamp_zero",
                     "stamp_1s_ahead", "stamp_1e6s_ahead"]
ODOM_FRAME_FAULTS = ["frame_other_robot", "frame_empty", "frame_map", "frame_trailing_space"]
STATE_FAULTS = ["length_0", "length_7", "length_9", "length_1000", "version_0", "version_2",
                "version_nan", "robot_other", "robot_0", "robot_n_plus_1", "robot_-1",
                "robot_2.5", "robot_nan", "robot_1e12", "x_nan", "y_inf", "theta_nan",
                "estimate_x_nan", "estimate_y_-inf", "estimate_theta_nan", "x_1e9",
                "estimate_y_1e30"]
# Floods leave out the one large message: 1 kHz of 8 kB is a bandwidth test, not a fuzz.
STATE_FLOOD_FAULTS = [f for f in STATE_FAULTS if f != "length_1000"]


def odom_fault(kind, good, frame, other_frame, now):
    """A copy of the odometry `good` with one fault; stamped `now` unless the fault is a stamp."""
    m = copy.deepcopy(good)
    m.header.stamp = now
    p, q = m.pose.pose.position, m.pose.pose.orientation

    def quaternion(x, y, z, w):
        q.x, q.y, q.z, q.w = x, y, z, w

    def stamp(t):
        m.header.stamp = t

    def frame_id(f):
        m.header.frame_id = f

    faults = {
        "x_nan": lambda: setattr(p, "x", NAN),
        "y_inf": lambda: setattr(p, "y", INF),
        "z_nan": lambda: setattr(p, "z", NAN),
        "x_1e9": lambda: setattr(p, "x", 1e9),
        "y_-1e30": lambda: setattr(p, "y", -1e30),
        "x_1e300": lambda: setattr(p, "x", 1e300),
        "q_w_nan": lambda: setattr(q, "w", NAN),
        # atan2(2 (w z + x y), 1 - 2 (y^2 + z^2)) of this is pi/2: finite, yet no rotation.
        "q_inf_with_finite_yaw": lambda: quaternion(0.0, 0.0, 1.0, INF),
        "q_zero": lambda: quaternion(0.0, 0.0, 0.0, 0.0),
        "q_not_unit": lambda: quaternion(3 * q.x, 3 * q.y, 3 * q.z, 3 * q.w),
        "stamp_older": lambda: stamp(good.header.stamp - rospy.Duration(0.05)),
        "stamp_repeated": lambda: stamp(good.header.stamp),
        "stamp_5s_old": lambda: stamp(now - rospy.Duration(5.0)),
        "stamp_zero": lambda: stamp(rospy.Time(0)),
        "stamp_1s_ahead": lambda: stamp(now + rospy.Duration(1.0)),
        "stamp_1e6s_ahead": lambda: stamp(now + rospy.Duration(1e6)),
        "frame_other_robot": lambda: frame_id(other_frame),
        "frame_empty": lambda: frame_id(""),
        "frame_map": lambda: frame_id("map"),
        "frame_trailing_space": lambda: frame_id(frame + " "),
    }
    faults[kind]()
    return m


def state_fault(kind, good, robots):
    """formation/state `good` (8 values) with one fault."""
    d = list(good)
    index = {"x": 2, "y": 3, "theta": 4, "estimate_x": 5, "estimate_y": 6, "estimate_theta": 7}
    if kind.startswith("length_"):
        n = int(kind[7:])
        d = (d * (n // 8 + 1))[:n]
    elif kind.startswith("version_"):
        d[0] = float(kind[8:])
    elif kind.startswith("robot_"):
        value = kind[6:]
        d[1] = {"other": 1.0 + (d[1] % robots), "0": 0.0, "n_plus_1": robots + 1.0}.get(value, None)
        if d[1] is None:
            d[1] = float(value)
    else:
        name, value = kind.rsplit("_", 1)
        d[index[name]] = float(value)
    return d


class OdometryRelay:
    """Robot P's odometry: the fleet's messages passed on unchanged, bad ones in between."""

    def __init__(self, topic_in, topic_out):
        self.cond = threading.Condition()
        self.latest = None      # the fleet's last message
        self.last_stamp = None  # the newest stamp sent as good data
        self.restamp = False    # a good flood sends the latest pose with fresh stamps
        self.good_count = 0
        self.good_at = 0.0
        self.pub = rospy.Publisher(topic_out, Odometry, queue_size=100, tcp_nodelay=True)
        self.sub = rospy.Subscriber(topic_in, Odometry, self.on_fleet, queue_size=10,
                                    tcp_nodelay=True)

    def on_fleet(self, msg):
        with self.cond:
            self.latest = msg
            # After a restamped flood the fleet's next stamps may be older than the flood's:
            # skipped, or the relay itself would send out-of-order stamps as good data.
            if self.restamp or (self.last_stamp is not None and msg.header.stamp <= self.last_stamp):
                return
            self.send_good(msg)

    def send_good(self, msg):
        self.pub.publish(msg)
        self.last_stamp = msg.header.stamp
        self.good_count += 1
        self.good_at = time.time()
        self.cond.notify_all()

    def send_restamped(self):
        with self.cond:
            m = copy.deepcopy(self.latest)
            m.header.stamp = rospy.Time.now()
            if self.last_stamp is not None and m.header.stamp <= self.last_stamp:
                m.header.stamp = self.last_stamp + rospy.Duration(0, 1000)
            self.send_good(m)

    def send_bad(self, msg):
        with self.cond:
            self.pub.publish(msg)

    def wait_good(self, after_count, timeout):
        with self.cond:
            return self.cond.wait_for(lambda: self.good_count > after_count, timeout)


class StateSource:
    """Robot Q's formation/state: its node's broadcasts watched, a second publisher beside it."""

    def __init__(self, topic):
        self.cond = threading.Condition()
        self.latest = None
        self.good_count = 0
        self.pub = rospy.Publisher(topic, Float64MultiArray, queue_size=100, tcp_nodelay=True)
        self.sub = rospy.Subscriber(topic, Float64MultiArray, self.on_state, queue_size=10,
                                    tcp_nodelay=True)

    def on_state(self, msg):
        if msg._connection_header.get("callerid") == rospy.get_name():
            return  # our own message
        with self.cond:
            self.latest = list(msg.data)
            self.good_count += 1
            self.cond.notify_all()

    def send(self, data):
        self.pub.publish(Float64MultiArray(data=data))

    def wait_good(self, after_count, timeout):
        with self.cond:
            return self.cond.wait_for(lambda: self.good_count > after_count, timeout)


class Commands:
    """The last time each robot sent a non-zero command (to start once everyone runs)."""

    def __init__(self, robots):
        self.moving_at = {}
        self.subs = [rospy.Subscriber("/robot%d/RosAria/cmd_vel" % k, Twist, self.on_cmd,
                                      callback_args=k, queue_size=10) for k in range(1, robots + 1)]

    def on_cmd(self, msg, k):
        if (msg.linear.x, msg.angular.z) != (0.0, 0.0):
            self.moving_at[k] = time.time()

    def all_moving(self, robots, within):
        now = time.time()
        return all(now - self.moving_at.get(k, -1e9) < within for k in range(1, robots + 1))


def die(message):
    print("hostile_publisher: error: " + message, file=sys.stderr)
    sys.exit(1)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--robots", type=int, default=4)
    p.add_argument("--pose-robot", type=int, default=1)
    p.add_argument("--state-robot", type=int, default=2)
    p.add_argument("--frame", default="robot1/odom", help="robot P's ~odom_frame")
    p.add_argument("--log", required=True)
    p.add_argument("--start-timeout", type=float, default=90.0)
    a = p.parse_args(rospy.myargv()[1:])
    if not 2 <= a.robots <= 64:
        die("--robots %d is outside [2, 64]" % a.robots)
    for name, k in (("--pose-robot", a.pose_robot), ("--state-robot", a.state_robot)):
        if not 1 <= k <= a.robots:
            die("%s %d is outside [1, %d]" % (name, k, a.robots))
    if a.pose_robot == a.state_robot:
        die("--pose-robot and --state-robot are both %d; they must differ" % a.pose_robot)
    rng = random.Random(a.seed)
    print("hostile_publisher: seed %d" % a.seed, flush=True)

    rospy.init_node("hostile")
    relay = OdometryRelay("/robot%d/RosAria/pose" % a.pose_robot,
                          "/robot%d/hostile/pose" % a.pose_robot)
    state = StateSource("/robot%d/formation/state" % a.state_robot)
    commands = Commands(a.robots)
    other_frame = a.frame.replace(str(a.pose_robot), str(a.state_robot), 1)
    odom_affects = [a.pose_robot]
    state_affects = [k for k in range(1, a.robots + 1) if k != a.state_robot]

    deadline = time.time() + a.start_timeout
    while not (commands.all_moving(a.robots, 1.0) and relay.latest is not None
               and state.latest is not None):
        if rospy.is_shutdown():
            sys.exit(1)
        if time.time() > deadline:
            die("not every robot sent a non-zero command within %.0f s (moving: %s)"
                % (a.start_timeout, sorted(commands.moving_at)))
        time.sleep(0.05)
    print("hostile_publisher: all %d robots move; phases start" % a.robots, flush=True)
    time.sleep(1.0)

    phases, faults = [], []

    def sleep_until(t):
        while not rospy.is_shutdown():
            left = t - time.time()
            if left <= 0:
                return
            time.sleep(min(left, 0.05))

    def sparse(name, kinds, source, send, affects):
        order = list(kinds)
        rng.shuffle(order)
        start = time.time()
        for kind in order:
            time.sleep(rng.uniform(0.35, 0.6))
            seen = source.good_count
            if not source.wait_good(seen, 2.0):
                die("phase %s: no good message on the topic for 2 s" % name)
            time.sleep(rng.uniform(0.025, 0.06))
            t = time.time()
            send(kind)
            faults.append({"t": t, "phase": name, "fault": kind, "affects": affects})
        time.sleep(0.6)
        phases.append({"name": name, "kind": "sparse", "start": start, "end": time.time(),
                       "affects": affects, "sent": len(order)})
        print("hostile_publisher: %s: %d bad messages" % (name, len(order)), flush=True)

    def flood(name, expect, send_one, affects):
        start = time.time()
        n = 0
        while not rospy.is_shutdown():
            now = time.time()
            if now >= start + FLOOD_S:
                break
            send_one()
            n += 1
            sleep_until(start + n / FLOOD_HZ)
        end = time.time()
        phases.append({"name": name, "kind": "flood_" + expect, "start": start, "end": end,
                       "affects": affects, "sent": n, "rate_hz": n / (end - start)})
        print("hostile_publisher: %s: %d messages in %.2f s (%.0f Hz)"
              % (name, n, end - start, n / (end - start)), flush=True)

    def send_odom(kind):
        with relay.cond:
            good = relay.latest
        relay.send_bad(odom_fault(kind, good, a.frame, other_frame, rospy.Time.now()))

    def send_state(kind):
        with state.cond:
            good = state.latest
        state.send(state_fault(kind, good, a.robots))

    def good_odom_flood():
        relay.restamp = True  # the fleet's own messages would now be out of order: held back
        flood("flood_good_odom", "good", relay.send_restamped, odom_affects)
        relay.restamp = False

    def repeat_state():
        with state.cond:
            good = state.latest
        state.send(good)

    odom_kinds = ODOM_VALUE_FAULTS + ODOM_STAMP_FAULTS + ODOM_FRAME_FAULTS
    for run_phase in [
            lambda: sparse("odom_values", ODOM_VALUE_FAULTS, relay, send_odom, odom_affects),
            lambda: sparse("odom_stamps", ODOM_STAMP_FAULTS, relay, send_odom, odom_affects),
            lambda: sparse("odom_frames", ODOM_FRAME_FAULTS, relay, send_odom, odom_affects),
            lambda: sparse("state_layout", STATE_FAULTS, state, send_state, state_affects),
            good_odom_flood,
            lambda: flood("flood_good_state", "good", repeat_state, state_affects),
            lambda: flood("flood_bad_odom", "bad", lambda: send_odom(rng.choice(odom_kinds)),
                          odom_affects),
            lambda: flood("flood_bad_state", "bad",
                          lambda: send_state(rng.choice(STATE_FLOOD_FAULTS)), state_affects)]:
        run_phase()
        time.sleep(GAP_S)  # good data only, before the next phase

    log = {"seed": a.seed, "pose_robot": a.pose_robot, "state_robot": a.state_robot,
           "robots": a.robots, "phases": phases, "faults": faults}
    tmp = a.log + ".tmp"
    with open(tmp, "w") as f:
        json.dump(log, f, indent=1)
    os.replace(tmp, a.log)
    print("hostile_publisher: phases done (%d sparse bad messages); relaying until stopped"
          % len(faults), flush=True)
    rospy.spin()


if __name__ == "__main__":
    main()
