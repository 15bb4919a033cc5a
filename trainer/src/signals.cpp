#include "formation/trainer/signals.h"

#include <csignal>

namespace formation::trainer {
namespace {
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }
}  // namespace

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int stop_requested() { return static_cast<int>(g_stop_signal); }
void clear_stop_request() { g_stop_signal = 0; }

}  // namespace formation::trainer
