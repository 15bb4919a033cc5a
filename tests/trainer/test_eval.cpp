// `formation eval` on a tiny checkpoint this test trains itself: the figures are present under
// their documented keys, deterministic, consistent with the trajectories CSV, and the analytic
// yardsticks behave as design.md §1 says (the plain controller reaches the formation; the
// avoidance variant collides no more often).
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "process_helpers.h"

namespace formation::trainer::testing {
namespace {

// The number after "\"<controller>\":{...\"<key>\":" in the eval JSON.
double figure(const std::string& json, const std::string& controller, const std::string& key) {
  const auto block = json.find("\"" + controller + "\":{");
  if (block == std::string::npos) return NAN;
  const auto end = json.find('}', block);
  const auto at = json.find("\"" + key + "\":", block);
  if (at == std::string::npos || at > end) return NAN;
  return std::atof(json.c_str() + at + key.size() + 3);
}

class TrainerEval : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    run_dir_ = fresh_dir("eval_run");
    const RunResult r = run(tiny_run(run_dir_, 20));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static fs::path run_dir_;
};
fs::path TrainerEval::run_dir_;

TEST_F(TrainerEval, FiguresUnderStableKeys) {
  const RunResult r = run(
      {"eval", "--checkpoint", (run_dir_ / "actor.bin").string(), "--episodes", "40", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const std::string c : {"learned", "analytic", "analytic_avoidance"}) {
    for (const std::string k :
         {"mean_final_error", "p95_final_error", "fraction_under_0_2", "collision_fraction",
          "min_distance", "fraction_in_formation", "time_to_formation_mean",
          "time_to_formation_median", "time_to_formation_p95", "mean_return"}) {
      EXPECT_FALSE(std::isnan(figure(r.out, c, k))) << c << "." << k << " in " << r.out;
    }
    EXPECT_GE(figure(r.out, c, "p95_final_error"), 0.0);
    EXPECT_GE(figure(r.out, c, "collision_fraction"), 0.0);
    EXPECT_LE(figure(r.out, c, "collision_fraction"), 1.0);
    EXPECT_GT(figure(r.out, c, "min_distance"), 0.0);
  }
  // design.md §1: the plain analytic controller gets every formation in place within 10 s...
  EXPECT_LE(figure(r.out, "analytic", "mean_final_error"), 0.05);
  EXPECT_EQ(figure(r.out, "analytic", "fraction_under_0_2"), 1.0);
  EXPECT_LE(figure(r.out, "analytic", "time_to_formation_median"),
            figure(r.out, "analytic", "time_to_formation_p95"));
  // ...but collides often; the potential field collides less.
  EXPECT_GT(figure(r.out, "analytic", "collision_fraction"), 0.1);
  EXPECT_LT(figure(r.out, "analytic_avoidance", "collision_fraction"),
            figure(r.out, "analytic", "collision_fraction"));
  // A 20-iteration policy has not learned the formation.
  EXPECT_GT(figure(r.out, "learned", "mean_final_error"), 0.2);
}

// approx_distance: the inferred run's approximations against its actors on the held-out rollout,
// from a full checkpoint; an actor.bin holds no approximations, so null.
TEST_F(TrainerEval, ApproximationDistanceOfAFullCheckpoint) {
  fs::path checkpoint;
  for (const auto& e : fs::directory_iterator(run_dir_ / "checkpoints")) checkpoint = e.path();
  ASSERT_FALSE(checkpoint.empty());
  const RunResult full =
      run({"eval", "--checkpoint", checkpoint.string(), "--episodes", "10", "--json"});
  ASSERT_EQ(full.exit_code, 0) << full.err;
  const auto at = full.out.find("\"approx_distance\":");
  ASSERT_NE(at, std::string::npos) << full.out;
  const std::string value = full.out.substr(at + 18, 4);
  ASSERT_NE(value, "null") << full.out;
  const double distance = std::atof(full.out.c_str() + at + 18);
  EXPECT_TRUE(std::isfinite(distance)) << full.out;
  // The untrained approximations' means are near 0, the actors' actions are not.
  EXPECT_GT(distance, 0.0) << full.out;
  const RunResult again = run({"eval", "--checkpoint", checkpoint.string(), "--episodes", "10",
                               "--json", "--threads", "2"});
  EXPECT_EQ(again.out, full.out);
  const RunResult actor = run(
      {"eval", "--checkpoint", (run_dir_ / "actor.bin").string(), "--episodes", "10", "--json"});
  ASSERT_EQ(actor.exit_code, 0) << actor.err;
  EXPECT_NE(actor.out.find("\"approx_distance\":null"), std::string::npos) << actor.out;
}

TEST_F(TrainerEval, DeterministicAndSeeded) {
  const std::string ckpt = (run_dir_ / "actor.bin").string();
  const RunResult a = run({"eval", "--checkpoint", ckpt, "--episodes", "10", "--json"});
  const RunResult b = run({"eval", "--checkpoint", ckpt, "--episodes", "10", "--json", "--threads",
                           "1", "--backend", "tbb"});
  const RunResult c =
      run({"eval", "--checkpoint", ckpt, "--episodes", "10", "--json", "--seed", "7"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out.substr(a.out.find("\"learned\"")), c.out.substr(c.out.find("\"learned\"")));
}

TEST_F(TrainerEval, TrajectoriesCsvMatchesTheFigures) {
  const fs::path csv = run_dir_.parent_path() / "traj.csv";
  const RunResult r =
      run({"eval", "--checkpoint", (run_dir_ / "actor.bin").string(), "--episodes", "1",
           "--controller", "analytic", "--trajectories", csv.string(), "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(csv);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header,
            "controller,episode,step,t,robot,x,y,theta,hand_x,hand_y,desired_x,desired_y,v,omega,"
            "error");
  std::map<int, double> error_sum;  // step -> sum over robots
  int rows = 0;
  std::string line;
  double max_speed = 0;
  while (std::getline(in, line)) {
    ++rows;
    std::vector<std::string> f;
    std::stringstream s(line);
    std::string item;
    while (std::getline(s, item, ',')) f.push_back(item);
    ASSERT_EQ(f.size(), 15U) << line;
    EXPECT_EQ(f[0], "analytic");
    const double x = std::atof(f[5].c_str()), y = std::atof(f[6].c_str());
    const double th = std::atof(f[7].c_str());
    // The hand point is d = 0.6 m ahead of the axle.
    EXPECT_NEAR(std::atof(f[8].c_str()), x + 0.6 * std::cos(th), 1e-4);
    EXPECT_NEAR(std::atof(f[9].c_str()), y + 0.6 * std::sin(th), 1e-4);
    max_speed = std::max(max_speed, std::fabs(std::atof(f[12].c_str())));
    error_sum[std::atoi(f[2].c_str())] += std::atof(f[14].c_str());
  }
  EXPECT_EQ(rows, 101 * 4);          // steps 0..T for 4 robots
  EXPECT_LE(max_speed, 1.0 + 1e-5);  // |v| <= v_max
  EXPECT_GT(max_speed, 0.1);         // the twist is recorded (set_record_twist), not left zero
  const double final_error = error_sum[100] / 4;
  EXPECT_NEAR(final_error, figure(r.out, "analytic", "mean_final_error"), 1e-3);
}

}  // namespace
}  // namespace formation::trainer::testing
