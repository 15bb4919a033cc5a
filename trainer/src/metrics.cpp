#include "formation/trainer/metrics.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "formation/trainer/json_number.h"

namespace formation::trainer {
namespace {
std::string num(double v) { return json_number(v, 9); }
}  // namespace

std::string to_json(const MetricsLine& m) {
  std::string s = "{\"iteration\":" + std::to_string(m.iteration);
  s += ",\"env_steps\":" + std::to_string(m.env_steps);
  s += ",\"episodes\":" + std::to_string(m.episodes);
  s += ",\"interval_episodes\":" + std::to_string(m.interval_episodes);
  s += ",\"episode_reward\":" + num(m.episode_reward);
  s += ",\"formation_error\":" + num(m.formation_error);
  s += ",\"collision_fraction\":" + num(m.collision_fraction);
  s += ",\"collisions_per_episode\":" + num(m.collisions_per_episode);
  s += ",\"critic_loss\":" + num(m.critic_loss);
  s += ",\"actor_loss\":" + num(m.actor_loss);
  s += ",\"approx_loss\":" + num(m.approx_loss);
  s += ",\"approx_distance\":" + num(m.approx_distance);
  s += ",\"noise_std\":" + num(m.noise_std);
  s += ",\"steps_per_second\":" + num(m.steps_per_second);
  return s + "}";
}

MetricsWriter::MetricsWriter(const std::filesystem::path& path) {
  file_ = std::fopen(path.c_str(), "ab");
  if (file_ == nullptr) {
    throw std::runtime_error(path.string() + ": cannot open for appending (" +
                             std::strerror(errno) + ")");
  }
}

MetricsWriter::~MetricsWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void MetricsWriter::append(const MetricsLine& line) {
  const std::string text = to_json(line) + "\n";
  std::fwrite(text.data(), 1, text.size(), file_);
  std::fflush(file_);
}

}  // namespace formation::trainer
