// Running the formation binary under a real mpirun (Debian's Open MPI) on loopback.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "process_helpers.h"

namespace formation::trainer::testing {

inline std::string mpiexec() {
  const char* bin = std::getenv("FORMATION_MPIEXEC");
  if (bin == nullptr) throw std::runtime_error("FORMATION_MPIEXEC is not set");
  return bin;
}

// mpirun's settings for these machines (cluster-notes.md): as root, more ranks than cores, no
// binding (each rank sees both cores), shared memory and TCP over loopback only.
inline void use_local_mpi() {
  setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  setenv("OMPI_MCA_rmaps_base_oversubscribe", "1", 1);
  setenv("OMPI_MCA_hwloc_base_binding_policy", "none", 1);
  setenv("OMPI_MCA_btl", "self,vader,tcp", 1);
  setenv("OMPI_MCA_btl_tcp_if_include", "lo", 1);
  setenv("OMPI_MCA_oob_tcp_if_include", "lo", 1);
  setenv("OMPI_MCA_mpi_yield_when_idle", "1", 1);
}

// The direct children of `parent` (mpirun's ranks on one node), from /proc; waits up to ~10 s
// for `count` of them to appear. Empty when they do not.
inline std::vector<pid_t> child_processes(pid_t parent, std::size_t count) {
  const std::string path =
      "/proc/" + std::to_string(parent) + "/task/" + std::to_string(parent) + "/children";
  std::vector<pid_t> pids;
  for (int attempt = 0; attempt < 2000; ++attempt) {
    pids.clear();
    std::ifstream in(path);
    for (pid_t pid = 0; in >> pid;) pids.push_back(pid);
    if (pids.size() >= count) return pids;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return {};
}

// The value of `name` in the environment process `pid` was started with; empty when it has none
// (yet: a child just forked by mpirun has not exec'd formation).
inline std::string environment_of(pid_t pid, const std::string& name) {
  std::istringstream env(read_text("/proc/" + std::to_string(pid) + "/environ"));
  for (std::string entry; std::getline(env, entry, '\0');) {
    if (entry.rfind(name + "=", 0) == 0) return entry.substr(name.size() + 1);
  }
  return {};
}

// The `count` ranks mpirun `launcher` started, by rank (its children are not in rank order);
// waits up to ~10 s for each to have its OMPI_COMM_WORLD_RANK. Fewer when they do not.
inline std::map<int, pid_t> ranks_of(pid_t launcher, std::size_t count) {
  std::map<int, pid_t> ranks;
  for (int attempt = 0; attempt < 2000 && ranks.size() < count; ++attempt) {
    ranks.clear();
    for (pid_t child : child_processes(launcher, count)) {
      const std::string rank = environment_of(child, "OMPI_COMM_WORLD_RANK");
      if (!rank.empty()) ranks[std::stoi(rank)] = child;
    }
    if (ranks.size() < count) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return ranks;
}

// mpirun's arguments for `ranks` processes of formation with these arguments.
inline std::vector<std::string> under_mpirun(int ranks, const std::vector<std::string>& args) {
  std::vector<std::string> all = {"-np", std::to_string(ranks), formation_bin()};
  all.insert(all.end(), args.begin(), args.end());
  return all;
}

}  // namespace formation::trainer::testing
