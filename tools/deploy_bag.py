"""Reading rosbags of a deploy run (Debian's python3-rosbag): the robots' odometry, commands and
formation/state broadcasts, and the formation error against the slots. Shared by
tools/plot_rosbag.py and the ROS tests' checkers (tests/deploy/ros/check_*.py).

Topics: /robotK/RosAria/pose (nav_msgs/Odometry), /robotK/RosAria/cmd_vel (geometry_msgs/Twist),
/robotK/formation/state (std_msgs/Float64MultiArray, deploy_node.cpp's layout).
"""
import math

# The end-to-end test's formation (tests/data/actor.bin: Table II, d = 0.6 m, static reference).
DEFAULT_OFFSETS = "1.5,1.5;-1.5,1.5;1.5,-1.5;-1.5,-1.5"
DEFAULT_HAND_OFFSET = 0.6
DEFAULT_REFERENCE = "0,0,0"


def yaw_of(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def robot_of(topic, suffix):
    """K for /robotK/<suffix> (suffix like "RosAria/pose"), else None."""
    parts = topic.strip("/").split("/")
    tail = suffix.split("/")
    if len(parts) == 1 + len(tail) and parts[1:] == tail and parts[0].startswith("robot"):
        try:
            return int(parts[0][5:])
        except ValueError:
            return None
    return None


def twists(bag, robot=None):
    """{robot: [(bag time s, msg)]} for every cmd_vel topic."""
    out = {}
    for topic, msg, t in bag.read_messages():
        k = robot_of(topic, "RosAria/cmd_vel")
        if k is not None and (robot is None or k == robot):
            out.setdefault(k, []).append((t.to_sec(), msg))
    return out


def poses(bag):
    """{robot: [(stamp s, bag time s, x, y, theta)]}."""
    out = {}
    for topic, msg, t in bag.read_messages():
        k = robot_of(topic, "RosAria/pose")
        if k is not None:
            out.setdefault(k, []).append((msg.header.stamp.to_sec(), t.to_sec(),
                                          msg.pose.pose.position.x, msg.pose.pose.position.y,
                                          yaw_of(msg.pose.pose.orientation)))
    return out


def velocities(bag):
    """{robot: [(stamp s, vx, vy)]}: the odometry's own speed (RosAria's wheel speeds) along its
    heading, in the odometry frame."""
    out = {}
    for topic, msg, t in bag.read_messages():
        k = robot_of(topic, "RosAria/pose")
        if k is not None:
            v, theta = msg.twist.twist.linear.x, yaw_of(msg.pose.pose.orientation)
            out.setdefault(k, []).append((msg.header.stamp.to_sec(), v * math.cos(theta),
                                          v * math.sin(theta)))
    return out


def states(bag):
    """{robot: [(bag time s, data)]} of the formation/state broadcasts (8 doubles each)."""
    out = {}
    for topic, msg, t in bag.read_messages():
        k = robot_of(topic, "formation/state")
        if k is not None:
            out.setdefault(k, []).append((t.to_sec(), list(msg.data)))
    return out


def parse_offsets(text):
    """"x,y;x,y;..." -> [(x, y)]; raises ValueError naming the bad item."""
    out = []
    for item in text.split(";"):
        values = item.split(",")
        if len(values) != 2:
            raise ValueError("offset '%s' of '%s' is not x,y" % (item, text))
        out.append((float(values[0]), float(values[1])))
    return out


def parse_reference(text):
    values = text.split(",")
    if len(values) != 3:
        raise ValueError("reference '%s' is not x,y,theta" % text)
    return tuple(float(v) for v in values)


def desired_positions(offsets, reference):
    """p_i^d = c + R(theta_c) f_i for the static reference c = (x, y, theta)."""
    rx, ry, rt = reference
    return [(rx + math.cos(rt) * fx - math.sin(rt) * fy, ry + math.sin(rt) * fx + math.cos(rt) * fy)
            for fx, fy in offsets]


def hand_point(x, y, theta, hand_offset):
    return x + hand_offset * math.cos(theta), y + hand_offset * math.sin(theta)


def complete_pose_sets(pose_lists, n):
    """(stamps, {stamp: {robot: (x, y, theta)}}) for the stamps at which all robots 1..n have a
    pose: the fleet publishes every robot with the same stamp per cycle, so they join on it."""
    by_stamp = {}
    for k, seq in pose_lists.items():
        for stamp, _, x, y, th in seq:
            by_stamp.setdefault(stamp, {})[k] = (x, y, th)
    stamps = sorted(s for s, d in by_stamp.items() if all(k in d for k in range(1, n + 1)))
    return stamps, by_stamp
