// Running the formation binary under a real mpirun (Debian's Open MPI) on loopback.
#pragma once

#include <cstdlib>
#include <stdexcept>
#include <string>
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

// mpirun's arguments for `ranks` processes of formation with these arguments.
inline std::vector<std::string> under_mpirun(int ranks, const std::vector<std::string>& args) {
  std::vector<std::string> all = {"-np", std::to_string(ranks), formation_bin()};
  all.insert(all.end(), args.begin(), args.end());
  return all;
}

}  // namespace formation::trainer::testing
