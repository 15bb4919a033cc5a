// The processes one `formation sweep` is spread over. Under mpirun (in a build with MPI) they are
// MPI's world, and entry m of the seed list goes to rank m mod size; otherwise there is one
// process. Only the seeds' results travel between ranks (rank 0 gathers them), so the sweep's
// files do not depend on the rank count.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace formation::trainer {

// This process's rank as mpirun/mpiexec announces it in the environment (Open MPI, PMI or
// PMIx), before any MPI call; -1 when not started by an MPI launcher.
int launcher_rank();
// True when the process was started by mpirun/mpiexec.
bool launched_by_mpi();
// True when this build links MPI (FORMATION_WITH_MPI).
bool built_with_mpi();

class SweepRanks {
 public:
  // Joins MPI's world when launched by mpirun in a build with MPI. Throws UsageError when
  // launched by mpirun with more than one rank in a build without MPI (every rank would train
  // every seed into the same files).
  SweepRanks();
  ~SweepRanks();
  SweepRanks(const SweepRanks&) = delete;
  SweepRanks& operator=(const SweepRanks&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool owns(std::size_t entry) const { return static_cast<int>(entry % size_) == rank_; }

  // Collective: every rank's bytes in rank order at rank 0, nothing elsewhere.
  std::vector<std::vector<std::byte>> gather_at_root(std::span<const std::byte> mine) const;
  // Collective: rank 0's value everywhere.
  int broadcast_from_root(int value) const;
  // Collective: at rank 0, the first non-empty text in rank order (empty elsewhere).
  std::string first_text_at_root(const std::string& mine) const;
  // Collective: returns when every rank has called it. Waits by sleeping (1 ms steps), not by
  // spinning as MPI's blocking collectives do: a rank whose seeds are done must not take a core
  // from the ranks still training.
  void wait_for_all() const;

 private:
  int rank_ = 0;
  int size_ = 1;
  bool joined_ = false;
};

}  // namespace formation::trainer
