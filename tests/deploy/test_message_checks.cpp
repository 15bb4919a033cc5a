// The deploy node's message checks: each odometry and formation/state fault is refused with its
// reason, a refused message leaves the stamp history and the output as they were, and a
// well-formed message passes unchanged.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "formation/deploy/message_checks.h"

namespace fd = formation::deploy;
using Fault = fd::MessageFault;

namespace {

constexpr std::int64_t kClock = 1'700'000'000'000'000'000;  // ns, ROS time of the node's clock
constexpr std::int64_t kMs = 1'000'000;
const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

fd::MessageLimits limits() {
  fd::MessageLimits l;
  l.odom_frame = "robot1/odom";
  l.stamp_tolerance_s = 0.1;
  l.max_stamp_age_s = 0.5;
  l.max_position = 1000.0;
  return l;
}

// RosAria's odometry: yaw 0.3 rad as tf writes it.
fd::OdometryFields odometry(std::int64_t stamp_ns = kClock) {
  fd::OdometryFields m;
  m.frame_id = "robot1/odom";
  m.stamp_ns = stamp_ns;
  m.x = 1.5;
  m.y = -2.0;
  m.qz = std::sin(0.15);
  m.qw = std::cos(0.15);
  return m;
}

// Checks `m` against a history that has accepted a message stamped kClock - 100 ms.
Fault check_after_one(const fd::OdometryFields& m, fd::StampHistory& history,
                      const fd::MessageLimits& l = limits()) {
  EXPECT_EQ(fd::check_odometry(odometry(kClock - 100 * kMs), kClock - 100 * kMs, l, history),
            Fault::none);
  return fd::check_odometry(m, kClock, l, history);
}

std::vector<double> state_of_robot2() { return {1.0, 2.0, 2.2, 2.6, -2.0, 0.1, -0.2, 0.05}; }

Fault decode(const std::vector<double>& d, fd::PeerState& out, int peer = 1) {
  return fd::decode_formation_state(d.data(), d.size(), peer, limits(), out);
}

}  // namespace

TEST(OdometryChecks, AWellFormedMessagePassesAndBecomesTheNewestStamp) {
  fd::StampHistory history;
  EXPECT_EQ(fd::check_odometry(odometry(), kClock, limits(), history), Fault::none);
  EXPECT_TRUE(history.any);
  EXPECT_EQ(history.newest_ns, kClock);
  EXPECT_NEAR(fd::yaw_of(odometry()), 0.3, 1e-12);
  EXPECT_EQ(fd::check_odometry(odometry(kClock + 100 * kMs), kClock + 100 * kMs, limits(), history),
            Fault::none);
  EXPECT_EQ(history.newest_ns, kClock + 100 * kMs);
}

TEST(OdometryChecks, TheFrameMustBeOdomFrameUnlessNoneIsSet) {
  for (const char* frame : {"robot2/odom", "", "robot1/odom ", "map", "ROBOT1/odom"}) {
    fd::OdometryFields m = odometry();
    m.frame_id = frame;
    fd::StampHistory history;
    EXPECT_EQ(fd::check_odometry(m, kClock, limits(), history), Fault::wrong_frame) << frame;
    EXPECT_FALSE(history.any);
    fd::MessageLimits any_frame = limits();
    any_frame.odom_frame.clear();
    EXPECT_EQ(fd::check_odometry(m, kClock, any_frame, history), Fault::none) << frame;
  }
}

TEST(OdometryChecks, NonFiniteValuesAreRefused) {
  double fd::OdometryFields::*const fields[] = {&fd::OdometryFields::x,  &fd::OdometryFields::y,
                                                &fd::OdometryFields::z,  &fd::OdometryFields::qx,
                                                &fd::OdometryFields::qy, &fd::OdometryFields::qz,
                                                &fd::OdometryFields::qw};
  for (double fd::OdometryFields::*field : fields) {
    for (const double bad : {kNan, kInf, -kInf}) {
      fd::OdometryFields m = odometry();
      m.*field = bad;
      fd::StampHistory history;
      EXPECT_EQ(check_after_one(m, history), Fault::non_finite) << bad;
      EXPECT_EQ(history.newest_ns, kClock - 100 * kMs) << "a refused stamp was recorded";
    }
  }
  // An infinite quaternion whose yaw formula still gives a finite angle (pi/2).
  fd::OdometryFields m = odometry();
  m.qx = m.qy = 0.0;
  m.qz = 1.0;
  m.qw = kInf;
  ASSERT_TRUE(std::isfinite(fd::yaw_of(m)));
  fd::StampHistory history;
  EXPECT_EQ(fd::check_odometry(m, kClock, limits(), history), Fault::non_finite);
}

TEST(OdometryChecks, TheOrientationMustBeAUnitQuaternion) {
  const auto with_scale = [](double scale) {
    fd::OdometryFields m = odometry();
    m.qz *= scale;
    m.qw *= scale;
    fd::StampHistory history;
    return fd::check_odometry(m, kClock, limits(), history);
  };
  EXPECT_EQ(with_scale(0.0), Fault::bad_quaternion);
  EXPECT_EQ(with_scale(3.0), Fault::bad_quaternion);
  EXPECT_EQ(with_scale(-1.0), Fault::none);             // -q is the same rotation
  EXPECT_EQ(with_scale(1.004), Fault::none);            // |q|^2 = 1.008
  EXPECT_EQ(with_scale(1.006), Fault::bad_quaternion);  // |q|^2 = 1.012
  EXPECT_EQ(with_scale(0.996), Fault::none);
  EXPECT_EQ(with_scale(0.994), Fault::bad_quaternion);
  // A quaternion computed in float passes.
  fd::OdometryFields m = odometry();
  m.qz = static_cast<double>(std::sin(0.15F));
  m.qw = static_cast<double>(std::cos(0.15F));
  fd::StampHistory history;
  EXPECT_EQ(fd::check_odometry(m, kClock, limits(), history), Fault::none);
}

TEST(OdometryChecks, PositionsBeyondMaxPositionAreRefused) {
  for (const double x : {1000.0, -1000.0, 999.9}) {
    fd::OdometryFields m = odometry();
    m.x = x;
    fd::StampHistory history;
    EXPECT_EQ(fd::check_odometry(m, kClock, limits(), history), Fault::none) << x;
  }
  for (const double bad : {1000.001, -1e9, 1e30, 1e300, -1e300}) {
    for (const bool on_y : {false, true}) {
      fd::OdometryFields m = odometry();
      (on_y ? m.y : m.x) = bad;
      fd::StampHistory history;
      EXPECT_EQ(fd::check_odometry(m, kClock, limits(), history), Fault::out_of_range) << bad;
    }
  }
}

TEST(OdometryChecks, StampsMustBeNewerThanTheLastAccepted) {
  for (const std::int64_t stamp :
       {kClock - 100 * kMs, kClock - 100 * kMs - 1, kClock - 400 * kMs}) {
    fd::StampHistory history;
    EXPECT_EQ(check_after_one(odometry(stamp), history), Fault::stamp_not_newer) << stamp;
    EXPECT_EQ(history.newest_ns, kClock - 100 * kMs);
  }
  fd::StampHistory history;
  EXPECT_EQ(check_after_one(odometry(kClock - 100 * kMs + 1), history), Fault::none)
      << "one nanosecond newer is newer";
}

TEST(OdometryChecks, StampsAheadOfTheClockOrStaleOnArrivalAreRefused) {
  const auto at = [](std::int64_t stamp) {
    fd::StampHistory history;
    return fd::check_odometry(odometry(stamp), kClock, limits(), history);
  };
  EXPECT_EQ(at(kClock + 99 * kMs), Fault::none);
  EXPECT_EQ(at(kClock + 101 * kMs), Fault::stamp_ahead);
  EXPECT_EQ(at(kClock + 1'000'000 * 1000 * kMs), Fault::stamp_ahead);  // 1e6 s ahead
  EXPECT_EQ(at(kClock - 499 * kMs), Fault::none);
  EXPECT_EQ(at(kClock - 501 * kMs), Fault::stamp_stale);
  EXPECT_EQ(at(0), Fault::stamp_stale);  // an unstamped message
  fd::MessageLimits same_clock = limits();
  same_clock.stamp_tolerance_s = 0.0;
  fd::StampHistory history;
  EXPECT_EQ(fd::check_odometry(odometry(kClock + 1 * kMs), kClock, same_clock, history),
            Fault::stamp_ahead);
  EXPECT_EQ(fd::check_odometry(odometry(kClock), kClock, same_clock, history), Fault::none);
}

// A refused message must not move the history: a future stamp accepted into it would make every
// good message after it "out of order", and the robot would never move again.
TEST(OdometryChecks, ARefusedMessageDoesNotShutOutTheGoodOnesAfterIt) {
  fd::StampHistory history;
  ASSERT_EQ(fd::check_odometry(odometry(kClock), kClock, limits(), history), Fault::none);
  EXPECT_EQ(fd::check_odometry(odometry(kClock + 1'000'000LL * 1000 * kMs), kClock + 50 * kMs,
                               limits(), history),
            Fault::stamp_ahead);
  fd::OdometryFields nan_but_newest = odometry(kClock + 90 * kMs);
  nan_but_newest.x = kNan;
  EXPECT_EQ(fd::check_odometry(nan_but_newest, kClock + 90 * kMs, limits(), history),
            Fault::non_finite);
  fd::OdometryFields wrong_frame = odometry(kClock + 95 * kMs);
  wrong_frame.frame_id = "map";
  EXPECT_EQ(fd::check_odometry(wrong_frame, kClock + 95 * kMs, limits(), history),
            Fault::wrong_frame);
  EXPECT_EQ(history.newest_ns, kClock);
  EXPECT_EQ(fd::check_odometry(odometry(kClock + 80 * kMs), kClock + 100 * kMs, limits(), history),
            Fault::none);
}

TEST(OdometryChecks, ExtremeStampsAndClocksAreRefusedWithoutOverflow) {
  constexpr std::int64_t lo = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t hi = std::numeric_limits<std::int64_t>::max();
  fd::StampHistory history;
  EXPECT_EQ(fd::check_odometry(odometry(hi), lo, limits(), history), Fault::stamp_ahead);
  EXPECT_EQ(fd::check_odometry(odometry(lo), hi, limits(), history), Fault::stamp_stale);
  EXPECT_EQ(fd::check_odometry(odometry(hi), hi, limits(), history), Fault::none);
  EXPECT_EQ(fd::check_odometry(odometry(hi), hi, limits(), history), Fault::stamp_not_newer);
}

TEST(FormationStateDecoding, WhatIsEncodedDecodesExactly) {
  const fd::Pose2D pose{2.2, 2.6, -2.0};
  const fd::ReferenceEstimate estimate{0.1, -0.2, 0.05};
  const auto data = fd::encode_formation_state(1, pose, estimate);
  EXPECT_EQ(std::vector<double>(data.begin(), data.end()), state_of_robot2());
  fd::PeerState out;
  ASSERT_EQ(fd::decode_formation_state(data.data(), data.size(), 1, limits(), out), Fault::none);
  EXPECT_EQ(out.pose.x, pose.x);
  EXPECT_EQ(out.pose.y, pose.y);
  EXPECT_EQ(out.pose.theta, pose.theta);
  EXPECT_EQ(out.estimate.x, estimate.x);
  EXPECT_EQ(out.estimate.y, estimate.y);
  EXPECT_EQ(out.estimate.theta, estimate.theta);
  // Headings may be any finite angle (the controller reduces them), positions up to the bound.
  std::vector<double> d = state_of_robot2();
  d[4] = 1e300;
  d[7] = -40.0;
  d[2] = -1000.0;
  EXPECT_EQ(decode(d, out), Fault::none);
}

TEST(FormationStateDecoding, AWrongLengthVersionOrRobotIsRefused) {
  fd::PeerState out;
  EXPECT_EQ(fd::decode_formation_state(nullptr, 0, 1, limits(), out), Fault::wrong_length);
  for (const std::size_t n : {1U, 7U, 9U, 16U, 1000U}) {
    std::vector<double> d = state_of_robot2();
    d.resize(n, 0.0);
    EXPECT_EQ(decode(d, out), Fault::wrong_length) << n;
  }
  for (const double version : {0.0, 2.0, kNan, kInf, std::nextafter(1.0, 2.0)}) {
    std::vector<double> d = state_of_robot2();
    d[0] = version;
    EXPECT_EQ(decode(d, out), Fault::wrong_version) << version;
  }
  // On robot 2's topic (peer 1, 0-based): another robot's index, out of range, not an integer.
  for (const double robot : {1.0, 3.0, 0.0, 5.0, -1.0, 2.5, 1e12, kNan, -kInf}) {
    std::vector<double> d = state_of_robot2();
    d[1] = robot;
    EXPECT_EQ(decode(d, out), Fault::wrong_robot) << robot;
  }
  EXPECT_EQ(decode(state_of_robot2(), out, 2), Fault::wrong_robot)
      << "robot 2's state on robot 3's topic";
}

TEST(FormationStateDecoding, NonFiniteOrHugeValuesAreRefused) {
  fd::PeerState out;
  for (std::size_t k = 2; k < fd::kFormationStateSize; ++k) {
    for (const double bad : {kNan, kInf, -kInf}) {
      std::vector<double> d = state_of_robot2();
      d[k] = bad;
      EXPECT_EQ(decode(d, out), Fault::non_finite) << "value " << k;
    }
  }
  for (const std::size_t k : {2U, 3U, 5U, 6U}) {  // x, y, x_c, y_c
    for (const double bad : {1000.5, -1e9, 1e30, 1e300}) {
      std::vector<double> d = state_of_robot2();
      d[k] = bad;
      EXPECT_EQ(decode(d, out), Fault::out_of_range) << "value " << k << " = " << bad;
    }
  }
}

TEST(FormationStateDecoding, ARefusedMessageLeavesTheOutputUntouched) {
  fd::PeerState out;
  out.pose = {7.0, 8.0, 9.0};
  std::vector<double> d = state_of_robot2();
  d[6] = kNan;
  ASSERT_EQ(decode(d, out), Fault::non_finite);
  EXPECT_EQ(out.pose.x, 7.0);
  EXPECT_EQ(out.pose.theta, 9.0);
}

TEST(MessageChecks, EveryFaultHasAReason) {
  for (int f = 0; f <= static_cast<int>(Fault::wrong_robot); ++f) {
    const std::string reason = fd::to_string(static_cast<Fault>(f));
    EXPECT_FALSE(reason.empty());
    EXPECT_NE(reason, "unknown") << f;
  }
}

TEST(MessageChecks, ValidationNamesTheFieldAndTheRange) {
  const auto message = [](fd::MessageLimits l) {
    try {
      fd::validate(l);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(message(limits()), "");
  fd::MessageLimits l = limits();
  l.stamp_tolerance_s = -0.1;
  EXPECT_EQ(message(l),
            "message limits: stamp_tolerance_s = -0.1 is outside the valid range [0, 10]");
  l = limits();
  l.max_position = kNan;
  EXPECT_EQ(message(l), "message limits: max_position = nan is outside the valid range [1, 1e+06]");
  l = limits();
  l.max_stamp_age_s = 11.0;
  EXPECT_EQ(message(l), "message limits: max_stamp_age_s = 11 is outside the valid range [0, 10]");
}
