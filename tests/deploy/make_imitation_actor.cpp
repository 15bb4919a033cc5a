// deploy_make_imitation_actor OUT.bin [SEED]: trains a 12-64-64-2 tanh actor by imitation of the
// analytic controller with avoidance (envs/analytic_controller.h) and writes it as an actor
// export for four robots. A fallback for the end-to-end ROS test while no MADDPG actor of the
// trainer meets the test's bar; tests/data/README.md says which actor is shipped and how it was
// made.
//
// Data: B formations of the default FormationParams driven by the teacher plus Gaussian action
// noise (for state coverage); labels are the teacher's clean, clipped actions at the visited
// states. The teacher's action is a function of the observation alone (a = k (p^d - h) plus
// repulsion from the relative positions), so one network fits every agent; the export holds
// four copies. Training: plain minibatch Adam on the squared error of the tanh output (scaled
// by v_max) against the label, single-threaded Eigen, seeded.
#include <Eigen/Core>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "formation/core/actor_export.h"
#include "formation/core/build_info.h"
#include "formation/core/rng.h"
#include "formation/envs/formation_params_schema.h"
#include "formation/envs/analytic_controller.h"
#include "formation/envs/formation_batch.h"

namespace fe = formation::envs;
using Mat = Eigen::MatrixXf;

namespace {

struct Net {
  Mat w1, w2, w3;
  Eigen::RowVectorXf b1, b2, b3;
};

void init(Net& n, int in, int h, formation::rng::Lane& lane) {
  auto fill = [&lane](Mat& m, float r) {
    for (Eigen::Index k = 0; k < m.size(); ++k) m.data()[k] = lane.next_uniform(-r, r);
  };
  n.w1 = Mat(in, h);
  n.w2 = Mat(h, h);
  n.w3 = Mat(h, 2);
  fill(n.w1, 1.0F / std::sqrt(static_cast<float>(in)));
  fill(n.w2, 1.0F / std::sqrt(static_cast<float>(h)));
  fill(n.w3, 3e-3F);
  n.b1 = Eigen::RowVectorXf::Zero(h);
  n.b2 = Eigen::RowVectorXf::Zero(h);
  n.b3 = Eigen::RowVectorXf::Zero(2);
}

// Flat parameters in mlp_shape.h's layout: per layer W (in x out, column-major) then b.
std::vector<float> flatten(const Net& n) {
  std::vector<float> p;
  auto put = [&p](const float* d, Eigen::Index count) { p.insert(p.end(), d, d + count); };
  put(n.w1.data(), n.w1.size());
  put(n.b1.data(), n.b1.size());
  put(n.w2.data(), n.w2.size());
  put(n.b2.data(), n.b2.size());
  put(n.w3.data(), n.w3.size());
  put(n.b3.data(), n.b3.size());
  return p;
}

struct Adam {
  std::vector<Mat> m, v;
  int t = 0;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT.bin [SEED]\n", argv[0]);
    return 2;
  }
  const std::uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  const fe::FormationParams params;  // the paper's formation, design.md defaults
  const int n_robots = params.num_robots;
  const int dim = fe::observation_dim(params);
  formation::par::Executor executor;

  // ---- data ------------------------------------------------------------------------------
  const int formations = 512, steps = 300;  // three episodes per formation
  fe::FormationBatch batch(params, formations, seed);
  fe::AnalyticControllerParams teacher;
  teacher.avoidance = true;
  std::vector<float> clean(static_cast<std::size_t>(batch.action_size()));
  std::vector<float> noisy(clean.size());
  const std::int64_t samples = static_cast<std::int64_t>(formations) * steps * n_robots;
  Mat x(samples, dim), y(samples, 2);
  formation::rng::Lane noise(seed, formation::rng::Stream::test, 77);
  std::int64_t row = 0;
  for (int s = 0; s < steps; ++s) {
    fe::analytic_actions(executor, batch, teacher, clean);
    const std::span<const float> obs = batch.observations();
    for (int i = 0; i < n_robots; ++i) {
      for (int k = 0; k < formations; ++k, ++row) {
        for (int f = 0; f < dim; ++f) {
          x(row, f) = obs[static_cast<std::size_t>((i * dim + f) * formations + k)];
        }
        const float ax = clean[static_cast<std::size_t>((i * 2) * formations + k)];
        const float ay = clean[static_cast<std::size_t>((i * 2 + 1) * formations + k)];
        const fe::Vec2 a = fe::applied_action(ax, ay, params.v_max);
        y(row, 0) = std::clamp(a.x / params.v_max, -0.995F, 0.995F);
        y(row, 1) = std::clamp(a.y / params.v_max, -0.995F, 0.995F);
      }
    }
    // Noise decays over each episode so the data also holds the settled, in-formation states.
    const float std_dev =
        0.3F * (1.0F - static_cast<float>(s % params.horizon) / static_cast<float>(params.horizon));
    for (std::size_t q = 0; q < clean.size(); ++q)
      noisy[q] = clean[q] + std_dev * noise.next_normal();
    batch.step(executor, noisy);
  }

  // ---- training ----------------------------------------------------------------------------
  const int hidden = 64, batch_size = 1024, iterations = 6000;
  Net net;
  formation::rng::Lane init_lane(seed, formation::rng::Stream::net_init, 0);
  init(net, dim, hidden, init_lane);
  Adam adam;
  const auto shapes = std::vector<std::pair<Eigen::Index, Eigen::Index>>{
      {dim, hidden}, {1, hidden}, {hidden, hidden}, {1, hidden}, {hidden, 2}, {1, 2}};
  for (const auto& [r, c] : shapes) {
    adam.m.push_back(Mat::Zero(r, c));
    adam.v.push_back(Mat::Zero(r, c));
  }
  formation::rng::Lane pick(seed, formation::rng::Stream::minibatch, 0);
  Mat xb(batch_size, dim), yb(batch_size, 2);
  double loss_window = 0.0;
  for (int it = 1; it <= iterations; ++it) {
    for (int r = 0; r < batch_size; ++r) {
      const auto idx =
          static_cast<Eigen::Index>(pick.next_below(static_cast<std::uint32_t>(samples)));
      xb.row(r) = x.row(idx);
      yb.row(r) = y.row(idx);
    }
    const Mat z1 = (xb * net.w1).rowwise() + net.b1;
    const Mat h1 = z1.cwiseMax(0.0F);
    const Mat z2 = (h1 * net.w2).rowwise() + net.b2;
    const Mat h2 = z2.cwiseMax(0.0F);
    const Mat out = ((h2 * net.w3).rowwise() + net.b3).array().tanh().matrix();
    const Mat diff = out - yb;
    loss_window += static_cast<double>(diff.squaredNorm()) / batch_size;
    const Mat d3 = (2.0F / batch_size) * diff.cwiseProduct((1.0F - out.array().square()).matrix());
    const Mat d2 =
        (d3 * net.w3.transpose()).cwiseProduct((z2.array() > 0.0F).cast<float>().matrix());
    const Mat d1 =
        (d2 * net.w2.transpose()).cwiseProduct((z1.array() > 0.0F).cast<float>().matrix());
    const std::vector<Mat> grads = {xb.transpose() * d1, d1.colwise().sum(),  h1.transpose() * d2,
                                    d2.colwise().sum(),  h2.transpose() * d3, d3.colwise().sum()};
    // Adam with a step decay of the learning rate for the fine fit near the slots.
    const float lr = it < iterations / 2 ? 3e-3F : (it < 5 * iterations / 6 ? 1e-3F : 3e-4F);
    ++adam.t;
    const float c1 = 1.0F - std::pow(0.9F, static_cast<float>(adam.t));
    const float c2 = 1.0F - std::pow(0.999F, static_cast<float>(adam.t));
    float* targets[] = {net.w1.data(), net.b1.data(), net.w2.data(),
                        net.b2.data(), net.w3.data(), net.b3.data()};
    for (std::size_t p = 0; p < grads.size(); ++p) {
      adam.m[p] = 0.9F * adam.m[p] + 0.1F * grads[p];
      adam.v[p] = 0.999F * adam.v[p] + 0.001F * grads[p].cwiseProduct(grads[p]);
      const Mat stepm = (lr / c1) * adam.m[p].array() / ((adam.v[p].array() / c2).sqrt() + 1e-8F);
      Eigen::Map<Mat> target(targets[p], grads[p].rows(), grads[p].cols());
      target -= stepm;
    }
    if (it % 1000 == 0) {
      std::printf("iteration %d: mean squared error %.6f\n", it, loss_window / 1000.0);
      loss_window = 0.0;
    }
  }

  formation::ActorExport a;
  a.num_robots = n_robots;
  a.observation_dim = dim;
  a.observation_layout = fe::observation_layout(params);
  const std::vector<float> flat = flatten(net);
  for (int i = 0; i < n_robots; ++i) {
    a.shapes.push_back(
        {{dim, hidden, hidden, 2},
         {formation::Activation::relu, formation::Activation::relu, formation::Activation::tanh}});
    a.params.push_back(flat);
    a.action_scale.push_back(params.v_max);
  }
  a.env_params = formation::envs::param_texts(params);
  a.build_fingerprint = formation::build_info::fingerprint;
  a.seed = seed;
  a.iteration = iterations;
  formation::save_actor_export(argv[1], a);
  std::printf("wrote %s\n", argv[1]);
  return 0;
}
