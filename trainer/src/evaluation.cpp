#include "formation/trainer/evaluation.h"

#include <algorithm>
#include <cmath>

#include "formation/core/mlp_inference.h"
#include "formation/core/percentile.h"
#include "formation/envs/formation_batch.h"
#include "formation/envs/robot_model.h"

namespace formation::trainer {
namespace {

double mean(const std::vector<double>& v) {
  if (v.empty()) return -1;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

void write_rows(std::FILE* f, const char* name, const envs::FormationBatch& batch,
                const envs::FormationParams& params, int step, int episodes) {
  const envs::FormationState& s = batch.state();
  const int B = batch.num_formations();
  const int N = batch.num_robots();
  for (int k = 0; k < episodes; ++k) {
    for (int i = 0; i < N; ++i) {
      const std::size_t at =
          static_cast<std::size_t>(i) * static_cast<std::size_t>(B) + static_cast<std::size_t>(k);
      const float c = std::cos(s.robot_theta[at]);
      const float sn = std::sin(s.robot_theta[at]);
      const envs::Vec2 hand =
          envs::hand_point(s.robot_x[at], s.robot_y[at], c, sn, params.hand_offset);
      const envs::Vec2 desired =
          envs::desired_position({s.estimate_x[at], s.estimate_y[at], s.estimate_theta[at]},
                                 params.offsets[static_cast<std::size_t>(i)]);
      const double error = std::hypot(desired.x - hand.x, desired.y - hand.y);
      std::fprintf(f, "%s,%d,%d,%.4f,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n", name,
                   k, step, static_cast<double>(step) * static_cast<double>(params.dt), i,
                   static_cast<double>(s.robot_x[at]), static_cast<double>(s.robot_y[at]),
                   static_cast<double>(s.robot_theta[at]), static_cast<double>(hand.x),
                   static_cast<double>(hand.y), static_cast<double>(desired.x),
                   static_cast<double>(desired.y), static_cast<double>(s.last_v[at]),
                   static_cast<double>(s.last_omega[at]), error);
    }
  }
}

// Smallest axle distance of formation k now.
float min_pair_distance(const envs::FormationState& s, int k, int N, int B) {
  float best = INFINITY;
  for (int i = 0; i < N; ++i) {
    for (int j = i + 1; j < N; ++j) {
      const std::size_t a = static_cast<std::size_t>(i * B + k);
      const std::size_t b = static_cast<std::size_t>(j * B + k);
      best = std::min(best, std::hypot(s.robot_x[a] - s.robot_x[b], s.robot_y[a] - s.robot_y[b]));
    }
  }
  return best;
}

}  // namespace

const char* to_string(EvalController controller) {
  switch (controller) {
    case EvalController::learned:
      return "learned";
    case EvalController::analytic:
      return "analytic";
    case EvalController::analytic_avoidance:
      return "analytic_avoidance";
  }
  return "?";
}

ControllerFigures evaluate_controller(const par::Executor& executor,
                                      const envs::FormationParams& params_in,
                                      const ActorExport* actors, EvalController controller,
                                      int episodes, std::uint64_t seed,
                                      const envs::AnalyticControllerParams& analytic_in,
                                      TrajectorySink* trajectories,
                                      ApproximationCheck* approximations) {
  // One step longer than the episode, so the batch does not auto-reset before the last state
  // has been read; the dynamics do not depend on the horizon.
  envs::FormationParams params = params_in;
  const int T = params.horizon;
  params.horizon = T + 1;
  envs::FormationBatch batch(params, episodes, seed, rng::Stream::evaluation);
  batch.set_record_twist(trajectories != nullptr);  // the trajectory rows carry (v, omega)
  const int B = episodes;
  const int N = batch.num_robots();
  const int O = batch.observation_dim();
  std::vector<float> actions(static_cast<std::size_t>(batch.action_size()));

  std::vector<MlpInference> nets;
  std::vector<float> scales;
  if (controller == EvalController::learned) {
    if (actors == nullptr)
      throw std::invalid_argument("evaluate: the learned controller needs actors");
    if (actors->num_robots != N || actors->observation_dim != O) {
      throw std::invalid_argument("evaluate: actors for " + std::to_string(actors->num_robots) +
                                  " robots / " + std::to_string(actors->observation_dim) +
                                  " observations, environment has " + std::to_string(N) + " / " +
                                  std::to_string(O));
    }
    for (int i = 0; i < N; ++i) {
      nets.emplace_back(actors->shapes[static_cast<std::size_t>(i)],
                        actors->params[static_cast<std::size_t>(i)], B);
      scales.push_back(actors->action_scale[static_cast<std::size_t>(i)]);
    }
  }
  std::vector<MlpInference> approx_nets;
  if (controller == EvalController::learned && approximations != nullptr) {
    for (const PolicyApproximation& a : *approximations->approximations) {
      if (a.other < 0 || a.other >= N || a.shape.input_size() != O || a.shape.output_size() < 2) {
        throw std::invalid_argument("evaluate: a policy approximation of agent " +
                                    std::to_string(a.other) + " does not fit the environment");
      }
      approx_nets.emplace_back(a.shape, a.params, B);
    }
  }
  envs::AnalyticControllerParams analytic = analytic_in;
  analytic.avoidance = controller == EvalController::analytic_avoidance;

  std::vector<double> final_error(static_cast<std::size_t>(B), 0.0);
  std::vector<double> ttf(static_cast<std::size_t>(B), -1.0);
  std::vector<std::uint8_t> collided(static_cast<std::size_t>(B), 0);
  std::vector<double> returns(static_cast<std::size_t>(B), 0.0);
  double min_distance = INFINITY;
  for (int k = 0; k < B; ++k) {
    min_distance =
        std::min(min_distance, static_cast<double>(min_pair_distance(batch.state(), k, N, B)));
  }
  const char* name = to_string(controller);
  const int traj_episodes = trajectories != nullptr ? std::min(trajectories->episodes, B) : 0;
  if (traj_episodes > 0) write_rows(trajectories->file, name, batch, params, 0, traj_episodes);

  for (int t = 0; t < T; ++t) {
    if (controller == EvalController::learned) {
      const float* obs = batch.observations().data();
      for (int i = 0; i < N; ++i) {
        const Eigen::Map<const Eigen::MatrixXf> x(obs + static_cast<std::ptrdiff_t>(i) * O * B, B,
                                                  O);
        const auto out = nets[static_cast<std::size_t>(i)].forward(x);
        for (int c = 0; c < 2; ++c) {
          for (int k = 0; k < B; ++k) {
            actions[static_cast<std::size_t>((i * 2 + c) * B + k)] =
                scales[static_cast<std::size_t>(i)] * out(k, c);
          }
        }
      }
      for (std::size_t p = 0; p < approx_nets.size(); ++p) {
        const PolicyApproximation& a = (*approximations->approximations)[p];
        const Eigen::Map<const Eigen::MatrixXf> x(
            obs + static_cast<std::ptrdiff_t>(a.other) * O * B, B, O);
        const auto mean = approx_nets[p].forward(x);
        for (int k = 0; k < B; ++k) {
          double sq = 0;
          for (int c = 0; c < 2; ++c) {
            const double diff =
                static_cast<double>(a.action_scale * mean(k, c)) -
                static_cast<double>(actions[static_cast<std::size_t>((a.other * 2 + c) * B + k)]);
            sq += diff * diff;
          }
          approximations->sum_distance += std::sqrt(sq);
          approximations->count += 1;
        }
      }
    } else {
      envs::analytic_actions(executor, batch, analytic, actions);
    }
    batch.step(executor, actions);
    const auto err = batch.formation_error();
    const auto pairs = batch.collision_pairs();
    const auto rew = batch.rewards();
    for (int k = 0; k < B; ++k) {
      const std::size_t kk = static_cast<std::size_t>(k);
      final_error[kk] = static_cast<double>(err[kk]);
      if (pairs[kk] > 0) collided[kk] = 1;
      if (ttf[kk] < 0 && err[kk] < params.formation_threshold) {
        ttf[kk] = static_cast<double>(t + 1) * static_cast<double>(params.dt);
      }
      double r = 0;
      for (int i = 0; i < N; ++i)
        r += static_cast<double>(rew[static_cast<std::size_t>(i * B + k)]);
      returns[kk] += r / N;
      min_distance =
          std::min(min_distance, static_cast<double>(min_pair_distance(batch.state(), k, N, B)));
    }
    if (traj_episodes > 0)
      write_rows(trajectories->file, name, batch, params, t + 1, traj_episodes);
  }

  ControllerFigures f;
  f.controller = name;
  f.episodes = B;
  f.mean_final_error = mean(final_error);
  f.p95_final_error = percentile(final_error, 0.95).value_or(-1);
  std::vector<double> reached;
  int under = 0, coll = 0;
  for (int k = 0; k < B; ++k) {
    const std::size_t kk = static_cast<std::size_t>(k);
    if (final_error[kk] < 0.2) ++under;
    if (collided[kk]) ++coll;
    if (ttf[kk] >= 0) reached.push_back(ttf[kk]);
  }
  f.fraction_under_0_2 = static_cast<double>(under) / B;
  f.collision_fraction = static_cast<double>(coll) / B;
  f.min_distance = min_distance;
  f.fraction_in_formation = static_cast<double>(reached.size()) / B;
  f.time_to_formation_mean = mean(reached);
  f.time_to_formation_median = percentile(reached, 0.5).value_or(-1);
  f.time_to_formation_p95 = percentile(reached, 0.95).value_or(-1);
  f.mean_return = mean(returns);
  return f;
}

std::string figures_text(const ControllerFigures& f) {
  char buffer[512];
  std::snprintf(buffer, sizeof(buffer),
                "%-19s error mean %.4f m  p95 %.4f m  <0.2 m %5.1f%%  collisions %5.1f%%  "
                "min dist %.3f m  in formation %5.1f%%  time to formation mean %.2f s median "
                "%.2f s p95 %.2f s",
                f.controller.c_str(), f.mean_final_error, f.p95_final_error,
                100 * f.fraction_under_0_2, 100 * f.collision_fraction, f.min_distance,
                100 * f.fraction_in_formation, f.time_to_formation_mean, f.time_to_formation_median,
                f.time_to_formation_p95);
  return buffer;
}

}  // namespace formation::trainer
