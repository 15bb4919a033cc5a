#include "formation/trainer/progress.h"

#include <utility>

#include <unistd.h>

#include <string>

namespace formation::trainer {
namespace {
std::string eta_text(double seconds) {
  if (!(seconds >= 0) || seconds > 1e7) return "--:--";
  const long s = static_cast<long>(seconds + 0.5);
  char buffer[32];
  if (s >= 3600) {
    std::snprintf(buffer, sizeof(buffer), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%02ld:%02ld", s / 60, s % 60);
  }
  return buffer;
}
}  // namespace

Progress::Progress(std::FILE* out, bool live, std::int64_t total_iterations, std::string prefix)
    : out_(out), live_(live), total_(total_iterations), prefix_(std::move(prefix)) {}

bool Progress::stream_is_terminal(std::FILE* out) { return ::isatty(::fileno(out)) == 1; }

void Progress::tick(std::int64_t iteration, const MetricsLine& latest, double seconds,
                    std::int64_t start_iteration) {
  if (out_ == nullptr || !live_) return;
  if (seconds - last_draw_ < 0.2 && iteration != total_) return;
  last_draw_ = seconds;
  const double done = static_cast<double>(iteration - start_iteration);
  const double rate = seconds > 0 ? done / seconds : 0;
  const double eta = rate > 0 ? static_cast<double>(total_ - iteration) / rate : -1;
  std::fprintf(out_,
               "\r\033[2K%siter %lld/%lld  %.3g steps/s  reward %.3f  error %.3f m  coll/ep %.3f  "
               "ETA %s",
               prefix_.c_str(), static_cast<long long>(iteration), static_cast<long long>(total_),
               latest.steps_per_second, latest.episode_reward, latest.formation_error,
               latest.collisions_per_episode, eta_text(eta).c_str());
  std::fflush(out_);
  dirty_ = true;
}

void Progress::log(const MetricsLine& m, double seconds, std::int64_t start_iteration) {
  if (out_ == nullptr || live_) return;
  const double done = static_cast<double>(m.iteration - start_iteration);
  const double rate = seconds > 0 ? done / seconds : 0;
  const double eta = rate > 0 ? static_cast<double>(total_ - m.iteration) / rate : -1;
  std::fprintf(out_,
               "%siter %lld/%lld steps %lld episodes %lld reward %.4f error %.4f m coll/ep %.4f "
               "critic %.4g actor %.4g approx %.4g noise %.3f %.3g steps/s ETA %s\n",
               prefix_.c_str(), static_cast<long long>(m.iteration), static_cast<long long>(total_),
               static_cast<long long>(m.env_steps), static_cast<long long>(m.episodes),
               m.episode_reward, m.formation_error, m.collisions_per_episode, m.critic_loss,
               m.actor_loss, m.approx_loss, m.noise_std, m.steps_per_second, eta_text(eta).c_str());
  std::fflush(out_);
}

void Progress::message(const char* text) {
  if (out_ == nullptr) return;
  if (live_ && dirty_) std::fputs("\n", out_);
  dirty_ = false;
  std::fputs(prefix_.c_str(), out_);
  std::fputs(text, out_);
  std::fputs("\n", out_);
  std::fflush(out_);
}

void Progress::finish() {
  if (out_ == nullptr) return;
  if (live_ && dirty_) std::fputs("\n", out_);
  dirty_ = false;
  std::fflush(out_);
}

}  // namespace formation::trainer
