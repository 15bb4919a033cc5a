// Running the real `formation` binary from tests: its path comes from the FORMATION_BIN
// environment variable that CMake sets to $<TARGET_FILE:formation>.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "formation/core/sha256.h"

namespace formation::trainer::testing {

namespace fs = std::filesystem;

inline std::string formation_bin() {
  const char* bin = std::getenv("FORMATION_BIN");
  if (bin == nullptr) throw std::runtime_error("FORMATION_BIN is not set");
  return bin;
}

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// NAME=value settings added to a child's environment.
using ExtraEnv = std::vector<std::pair<std::string, std::string>>;

// Starts `bin args...` with stdout/stderr going to files; returns the child's pid.
inline pid_t spawn_program(const std::string& bin, const std::vector<std::string>& args,
                           const fs::path& out, const fs::path& err, const ExtraEnv& env = {}) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    for (const auto& [name, value] : env) ::setenv(name.c_str(), value.c_str(), 1);
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(o, 1);
    ::dup2(e, 2);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(bin.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

// Starts `formation args...`.
inline pid_t spawn(const std::vector<std::string>& args, const fs::path& out, const fs::path& err) {
  return spawn_program(formation_bin(), args, out, err);
}

inline int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

inline RunResult run_program(const std::string& bin, const std::vector<std::string>& args,
                             const ExtraEnv& env = {}) {
  static int counter = 0;
  const fs::path dir = fs::temp_directory_path();
  const std::string tag = std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const fs::path out = dir / ("formation_test_out_" + tag);
  const fs::path err = dir / ("formation_test_err_" + tag);
  RunResult r;
  r.exit_code = wait_exit(spawn_program(bin, args, out, err, env));
  r.out = read_text(out);
  r.err = read_text(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

inline RunResult run(const std::vector<std::string>& args, const ExtraEnv& env = {}) {
  return run_program(formation_bin(), args, env);
}

// A fresh, empty directory under the temp dir.
inline fs::path fresh_dir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("formation_trainer_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p;
}

// The seed of a test's SIGKILL moments: random on purpose (any moment must be safe), printed so
// that FORMATION_KILL_SEED=<seed> replays a failure.
inline std::uint64_t kill_moments_seed() {
  const char* fixed_seed = std::getenv("FORMATION_KILL_SEED");
  const std::uint64_t seed =
      fixed_seed != nullptr ? std::stoull(fixed_seed) : std::random_device{}();
  std::printf("SIGKILL moments from FORMATION_KILL_SEED=%llu\n",
              static_cast<unsigned long long>(seed));
  std::fflush(stdout);
  return seed;
}

inline std::string sha(const fs::path& p) { return sha256_file_hex(p); }

inline int count_lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n' ? 1 : 0;
  return n;
}

// `args` with every deploy effect on (docs/envs.md, "Deploy effects") and an env block size that
// splits the formations, so that the thread, backend, rank and resume tests cover the effects'
// state, its checkpoint and its random draws.
inline std::vector<std::string> with_every_deploy_effect(std::vector<std::string> args) {
  for (const char* a : {"--gate", "true", "--gate-v-max", "0.5", "--observation-delay-steps", "2",
                        "--pose-noise-xy", "0.02", "--pose-noise-theta", "0.02",
                        "--actuation-scale-min", "0.8", "--actuation-scale-max", "1.2",
                        "--actuation-latency-max-steps", "2", "--env-block-size", "3"}) {
    args.emplace_back(a);
  }
  return args;
}

// The learning-recipe options off by default: MATD3, n-step returns and per-formation noise
// factors.
inline std::vector<std::string> with_recipe_options(std::vector<std::string> args) {
  // Episodes of 7 steps, so n-step returns stop at episode ends many times; both optional
  // observation field groups (the near-error fields' smoothness noise is scaled).
  for (const char* a : {"--algo", "matd3", "--n-step", "3", "--noise-scale-min", "0",
                        "--noise-scale-max", "2", "--horizon", "7", "--smoothness-weight", "0.5",
                        "--near-error-gain", "5", "--peer-headings", "true"}) {
    args.emplace_back(a);
  }
  return args;
}

// A small, quick run: few formations, small minibatch and buffer.
inline std::vector<std::string> tiny_run(const fs::path& out, int iterations, int threads = 1,
                                         const std::string& backend = "omp",
                                         const std::string& seed = "1") {
  return {"train",
          "--out",
          out.string(),
          "--iterations",
          std::to_string(iterations),
          "--formations",
          "8",
          "--batch-size",
          "64",
          "--block-size",
          "32",
          "--replay-capacity",
          "4000",
          "--warmup-iterations",
          "4",
          "--log-every",
          "5",
          "--checkpoint-every",
          "10",
          "--actor-hidden",
          "16,16",
          "--critic-hidden",
          "16,16",
          "--approx-hidden",
          "16,16",
          // The learning-rate decay and the approximations' latest samples are active in every
          // short run, so the resume, SIGKILL and thread-count tests cover them.
          "--lr-decay-start",
          "40",
          "--lr-decay-end",
          "400",
          "--lr-final-fraction",
          "0.3",
          "--approx-window",
          "100",
          "--eval-episodes",
          "0",
          "--plot",
          "false",
          "--threads",
          std::to_string(threads),
          "--backend",
          backend,
          "--seed",
          seed};
}

}  // namespace formation::trainer::testing
